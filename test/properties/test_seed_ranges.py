"""The seed protocol (merge_world.seeds): training, validation and test ranges are disjoint and clear of every range
that earlier decisions looked at; training draws from its own range; the decision tools refuse the test range and
the others say when they are pointed at it."""
from __future__ import annotations

import subprocess
import sys

import pytest

from merge_world.seeds import LOOKED_AT, TEST, TRAINING, VALIDATION


def test_the_ranges_are_disjoint_and_the_test_range_is_fresh():
    assert not VALIDATION.overlaps(TEST.start, TEST.stop - TEST.start)
    for seen in LOOKED_AT:
        assert not TEST.overlaps(seen.start, seen.stop - seen.start), seen


def test_a_training_draw_never_lands_in_the_validation_or_test_range():
    from merge_world.seeds import training_seed

    class Scripted:   # a generator that draws a test seed, a validation seed, then one of training's
        def __init__(self):
            self.values = [TEST.start + 3, VALIDATION.start, 123]

        def integers(self, low, high):
            assert (low, high) == (TRAINING.start, TRAINING.stop)
            return self.values.pop(0)
    assert training_seed(Scripted()) == 123


def test_the_tools_default_to_the_validation_range():
    from merge_offline.evaluate_rl import EVAL_SEED_BASE
    from merge_offline.train_config import TrainConfig
    assert EVAL_SEED_BASE in VALIDATION and TrainConfig().eval_seed_base in VALIDATION


def test_training_draws_its_episodes_from_the_training_range():
    from sumo_bridge.gym_env import MergeEnv
    env = MergeEnv()
    try:
        env.reset(seed=3)
        seeds = []
        for _ in range(5):
            env.reset()
            seeds.append(env.episode_seed)
    finally:
        env.close()
    assert all(s in TRAINING and s not in VALIDATION and s not in TEST for s in seeds) and len(set(seeds)) == 5


@pytest.mark.parametrize("script, args", [
    ("combined_breakdown.py", ["--model", "models/heavy", "--episodes", "2"]),
    ("pareto_st.py", ["--episodes", "2"]),
])
def test_a_decision_tool_refuses_the_test_range(script, args):
    proc = subprocess.run([sys.executable, f"scripts/{script}", *args, "--seed", str(TEST.start)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "overlap the test range" in proc.stderr, proc.stderr[-1000:]


def test_an_evaluation_on_the_test_range_says_so():
    proc = subprocess.run([sys.executable, "scripts/evaluate.py", "--agent", "gap_seeking", "--traffic", "low",
                           "--episodes", "1", "--workers", "1", "--seed", str(TEST.start + 5)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "looked at once, for the report" in proc.stderr, proc.stderr[-1000:]
