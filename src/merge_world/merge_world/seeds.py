"""The scenario seed ranges, defined once: what training draws from, what every decision looks at, and what the
report looks at once.

- training: the gym environment draws each training episode's seed from [0, 2^62), never from the validation or
  test range (training_seed: such a draw, one in about 2e11, is drawn again);
- validation: model selection, reward recipes, planner parameters and the diagnostic tools' defaults look here
  only (10,000,000 .. 19,999,999; RL training's periodic evaluations use it too);
- test: looked at once, when a report (the paper's tables, the robustness report) is generated, and nothing is
  changed because of it (40,000,000 .. 40,999,999). Tools that take decisions refuse it; the others warn.

Ranges that earlier decisions looked at, and that no test range may overlap: 0 .. 9,999 (development runs),
1,000,000 .. 1,003,999 (the paper's tables until 2026-12-17, which four decisions looked at), and 30,000,000 ..
30,000,999 (the equivalence comparisons of 2026-12-17). Shipped models trained before 2026-12-17 drew from all of
[0, 2^62): the chance that any of their 150,000-odd episodes fell in the test range is about 3e-8.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass


@dataclass(frozen=True)
class SeedRange:
    name: str
    start: int
    stop: int            # exclusive

    def __contains__(self, seed: int) -> bool:
        return self.start <= seed < self.stop

    def overlaps(self, first: int, n: int) -> bool:
        return first < self.stop and first + n > self.start


TRAINING = SeedRange("training", 0, 2 ** 62)   # less VALIDATION and TEST: training_seed()
VALIDATION = SeedRange("validation", 10_000_000, 20_000_000)
TEST = SeedRange("test", 40_000_000, 41_000_000)
LOOKED_AT = (SeedRange("development", 0, 10_000), SeedRange("tables until 2026-12-17", 1_000_000, 1_004_000),
             SeedRange("equivalence 2026-12-17", 30_000_000, 30_001_000))


def training_seed(rng) -> int:
    """A training episode's seed from ``rng`` (a numpy Generator): uniform over TRAINING, drawn again when it falls
    in the validation or test range (so the draws of every run that never met one are unchanged)."""
    while True:
        seed = int(rng.integers(TRAINING.start, TRAINING.stop))
        if seed not in VALIDATION and seed not in TEST:
            return seed


def guard_test_range(tool: str, first: int, n: int, decides: bool) -> None:
    """A tool pointed at seeds first .. first + n - 1: a tool that takes a decision (selection, tuning, a diagnostic's
    default) must not look at the test range (SystemExit, exit 2); any other tool says that it does."""
    if not TEST.overlaps(first, n):
        return
    what = f"{tool}: seeds {first}..{first + n - 1} overlap the test range {TEST.start}..{TEST.stop - 1}"
    if decides:
        print(f"{what}; decisions look at the validation range ({VALIDATION.start}..{VALIDATION.stop - 1}) only",
              file=sys.stderr)
        raise SystemExit(2)
    print(f"{what}: the test range is looked at once, for the report; nothing may be changed because of it",
          file=sys.stderr)
