"""Everything one training run needs, in one flat dataclass (CleanRL style): read it top to bottom.

Defaults are the paper's DDPG implementation (Section VII; the authors used autonomous-learning-library's DDPG;
where this differs from their code is listed in models/README.md). Load with :func:`load_train_config` from
``config/ddpg_default.yaml`` (unknown keys are rejected with a ConfigError naming the key), then apply
command-line overrides (``--total_steps 90000 --traffic medium``), see :func:`add_override_arguments`.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from merge_world.config import ConfigError, check, from_dict, load_yaml, parse_yaml, resolve_path, share_file
from merge_world.seeds import VALIDATION
from sumo_bridge.reward import RewardWeights

ALGORITHMS = ("ddpg", "td3", "sac")


@dataclass(frozen=True)
class TrainConfig:
    # --- what is learnt
    algorithm: str = "ddpg"          # "ddpg" (the paper's), "td3" or "sac" (stable-baselines3 implementations)
    traffic: str = "heavy"           # traffic model trained on (config/traffic_models.yaml)
    total_steps: int = 1_000_000     # environment steps (0.2 s ticks) to train for; the authors: 1e6 (+1e6 at lr/10)
    seed: int = 0                    # seeds torch, numpy, the action noise and the training-scenario sequence

    # --- DDPG hyper-parameters (the authors' values)
    discount: float = 0.98           # gamma
    learning_rate: float = 2e-4      # initial Adam learning rate of actor and critic
    lr_schedule: str = "cosine"      # "cosine": decays to 0 at total_steps (the authors'); "constant"
    batch_size: int = 100            # minibatch of transitions per gradient step
    polyak_tau: float = 0.005        # target networks: theta_target <- tau * theta + (1 - tau) * theta_target
    replay_size: int = 1_000_000     # replay buffer capacity (transitions)
    learning_starts: int = 5000      # warm-up: transitions collected before the first gradient step
    exploration_sigma: float = 0.5   # m/s^3, std of the Gaussian noise added to the jerk while training
    hidden_sizes: tuple[int, ...] = (400, 300)  # ReLU hidden layers, the same for the actor and the critic
    train_freq: int = 1              # environment steps between gradient phases
    gradient_steps: int = 1          # gradient steps per phase (1:1 with environment steps, as the authors)

    # --- reward r = w1 s(x, u) - w2 - w3 u^2 (the paper's Section VI; "chosen after some experimentation")
    reward_success: float = 10.0     # w1: +w1 on merging, -w1 on crashing
    reward_per_step: float = 0.02    # w2: charged every 0.2 s tick, for a short time to merge
    reward_jerk: float = 0.02        # w3: times the squared jerk command, (m/s^3)^2
    reward_courtesy: float = 0.0     # w4 (an extension; 0: the paper's reward): times the squared deceleration
                                     # imposed on the car behind beyond 3 m/s^2 (sumo_bridge.reward), (m/s^2)^2

    # --- evaluation, checkpoints, output
    eval_every: int = 10_000         # steps between deterministic evaluations (run at the next episode end)
    eval_episodes: int = 30          # episodes per periodic evaluation, scenario seeds eval_seed_base + k
    final_eval_episodes: int = 200   # episodes of the final evaluation of the exported actor
    eval_seed_base: int = 10_000_000  # held-out scenario seeds: the validation range (merge_world.seeds)
    checkpoint_every: int = 25_000   # steps between SB3 checkpoints (0: none)
    save_replay_buffer: bool = False  # also pickle the replay buffer with each checkpoint (large)
    output_dir: str = ""             # empty: runs/train/<traffic>-<algorithm>-s<seed>
    torch_threads: int = 1           # torch.set_num_threads

    def __post_init__(self) -> None:
        check(self.algorithm in ALGORITHMS, f"algorithm must be one of {', '.join(ALGORITHMS)}, got {self.algorithm!r}")
        check(self.lr_schedule in ("cosine", "constant"), f"lr_schedule must be cosine or constant, got {self.lr_schedule!r}")
        check(self.total_steps > 0, "total_steps must be > 0")
        check(self.seed >= 0, "seed must be >= 0")
        check(0.0 <= self.discount < 1.0, "discount must be in [0, 1)")
        check(self.learning_rate > 0, "learning_rate must be > 0")
        check(self.batch_size > 0, "batch_size must be > 0")
        check(0.0 < self.polyak_tau <= 1.0, "polyak_tau must be in (0, 1]")
        check(self.replay_size >= self.batch_size, "replay_size must be >= batch_size")
        check(self.learning_starts >= 0, "learning_starts must be >= 0")
        check(self.exploration_sigma >= 0, "exploration_sigma must be >= 0")
        check(len(self.hidden_sizes) >= 1 and all(h > 0 for h in self.hidden_sizes), "hidden_sizes must be positive")
        check(self.train_freq > 0 and self.gradient_steps > 0, "train_freq and gradient_steps must be > 0")
        check(self.eval_every > 0 and self.eval_episodes > 0, "eval_every and eval_episodes must be > 0")
        check(self.final_eval_episodes >= 0, "final_eval_episodes must be >= 0")
        check(self.eval_seed_base in VALIDATION, f"eval_seed_base must lie in the validation range {VALIDATION.start}..{VALIDATION.stop - 1} (merge_world.seeds), got {self.eval_seed_base}")
        check(self.checkpoint_every >= 0, "checkpoint_every must be >= 0")
        check(self.torch_threads >= 1, "torch_threads must be >= 1")
        check(min(self.reward_success, self.reward_per_step, self.reward_jerk, self.reward_courtesy) >= 0,
              "reward weights must be >= 0")

    # --- derived values
    def run_name(self) -> str:
        return f"{self.traffic}-{self.algorithm}-s{self.seed}"

    def resolved_output_dir(self, root: Path | None = None) -> Path:
        if self.output_dir:
            return Path(self.output_dir)
        return (root or Path.cwd()) / "runs" / "train" / self.run_name()

    def reward_weights(self) -> RewardWeights:
        return RewardWeights(self.reward_success, self.reward_per_step, self.reward_jerk, self.reward_courtesy)

    def scaled_noise_sigma(self, jerk_min: float, jerk_max: float) -> float:
        """The exploration std in SB3's [-1, 1] action space: SB3 adds the noise after scaling the action."""
        return self.exploration_sigma / ((jerk_max - jerk_min) / 2.0)

    def learning_rate_schedule(self) -> "CosineSchedule | float":
        return CosineSchedule(self.learning_rate) if self.lr_schedule == "cosine" else self.learning_rate

    def as_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["hidden_sizes"] = list(self.hidden_sizes)
        return d


class CosineSchedule:
    """SB3 learning-rate schedule: lr0 * (1 + cos(pi * progress)) / 2, progress = steps done / total (0 -> lr0, 1 -> 0).

    SB3 calls it with ``progress_remaining`` = 1 - progress (1 at the start, 0 at the end). A module-level class, so
    that SB3 can pickle it into its checkpoints.
    """

    def __init__(self, initial: float):
        self.initial = float(initial)

    def __call__(self, progress_remaining: float) -> float:
        progress = min(max(1.0 - float(progress_remaining), 0.0), 1.0)
        return self.initial * 0.5 * (1.0 + math.cos(math.pi * progress))

    def __repr__(self) -> str:
        return f"CosineSchedule({self.initial})"


DEFAULT_CONFIG_FILE = "ddpg_default.yaml"


def load_train_config(path: str | Path | None = None, overrides: dict[str, Any] | None = None) -> TrainConfig:
    """YAML file (default: the installed package://merge_offline/config/ddpg_default.yaml) + overrides -> validated
    TrainConfig."""
    path = resolve_path(path, "training config") if path else share_file("merge_offline", "config/" + DEFAULT_CONFIG_FILE)
    data = load_yaml(path) or {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping")
    data = {**data, **(overrides or {})}
    return from_dict(TrainConfig, data, "train")


def add_override_arguments(parser: argparse.ArgumentParser) -> None:
    """One ``--<field> VALUE`` option per TrainConfig field; VALUE is parsed as YAML (``--hidden_sizes [256,256]``)."""
    group = parser.add_argument_group("training configuration overrides (values parsed as YAML)")
    for f in dataclasses.fields(TrainConfig):
        group.add_argument(f"--{f.name}", dest=f"cfg_{f.name}", default=None, metavar=f.name.upper(),
                           help=f"default {f.default!r}")


def overrides_from_args(args: argparse.Namespace) -> dict[str, Any]:
    out = {}
    for f in dataclasses.fields(TrainConfig):
        raw = getattr(args, f"cfg_{f.name}", None)
        if raw is None:
            continue
        value = parse_yaml(raw) if raw != "" else ""
        if f.type in ("str", str) and not isinstance(value, str):
            value = str(raw)  # e.g. --output_dir 123 or --traffic yes stays a string
        out[f.name] = value
    return out


def save_train_config(cfg: TrainConfig, path: str | Path) -> None:
    with Path(path).open("w") as f:
        yaml.safe_dump(cfg.as_dict(), f, sort_keys=False)
