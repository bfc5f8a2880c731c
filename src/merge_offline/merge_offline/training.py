"""The stable-baselines3 side of training: env and model construction, the monitoring callback, the learning curve.

scripts/train.py strings these together; the tests use :func:`make_env` and :func:`build_model` for short runs.
This module imports SB3; the deployable side (policy.py, artefact.py) does not.
"""
from __future__ import annotations

import collections
import csv
import math
import time
from pathlib import Path
from typing import Callable

import gymnasium as gym
import numpy as np
from stable_baselines3 import DDPG, SAC, TD3
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import NormalActionNoise
from torch import nn

from sumo_bridge.gym_env import ENV_ID, MergeEnv   # importing sumo_bridge.gym_env registers the env id
from merge_world.observation import build_observation

from ddpg_policy.artefact import policy_from_sb3
from .evaluate_rl import eval_seeds, run_episodes, summarize
from .train_config import TrainConfig

ALGORITHM_CLASSES = {"ddpg": DDPG, "td3": TD3, "sac": SAC}
EPISODE_FIELDS = ["episode", "step", "seed", "outcome", "ticks", "time_to_merge", "mean_abs_jerk", "min_gap",
                  "max_highway_brake", "initial_speed", "return"]
EVAL_FIELDS = ["step", "episodes", "merge_rate", "crash_rate", "timeout_rate", "mean_abs_jerk", "time_to_merge",
               "return", "wall_s"]


def make_env(cfg: TrainConfig) -> gym.Env:
    """The gymnasium merge env for cfg.traffic (seeded by SB3 through the model's seed)."""
    return gym.make(ENV_ID, traffic=cfg.traffic, weights=cfg.reward_weights())


def build_model(cfg: TrainConfig, env: gym.Env):
    """An SB3 DDPG/TD3/SAC model with the paper's hyper-parameters from ``cfg``."""
    cls = ALGORITHM_CLASSES[cfg.algorithm]
    low, high = float(env.action_space.low[0]), float(env.action_space.high[0])
    sigma = cfg.scaled_noise_sigma(low, high)
    noise = NormalActionNoise(mean=np.zeros(1), sigma=np.full(1, sigma)) if cfg.algorithm != "sac" else None
    # fused Adam: the same update, one kernel instead of ~6 per tensor (about 10% faster training on one core)
    policy_kwargs = dict(net_arch=list(cfg.hidden_sizes), activation_fn=nn.ReLU,
                         optimizer_kwargs=dict(fused=True))
    return cls("MlpPolicy", env, learning_rate=cfg.learning_rate_schedule(), buffer_size=cfg.replay_size,
               learning_starts=cfg.learning_starts, batch_size=cfg.batch_size, tau=cfg.polyak_tau,
               gamma=cfg.discount, train_freq=cfg.train_freq, gradient_steps=cfg.gradient_steps,
               action_noise=noise, policy_kwargs=policy_kwargs, seed=cfg.seed, device="cpu", verbose=0)


def merge_env_of(model) -> MergeEnv:
    """The MergeEnv inside the model's (single-env) DummyVecEnv."""
    venv = model.get_env()
    envs = getattr(venv, "envs", None)
    if not envs or len(envs) != 1:
        raise RuntimeError("expected a DummyVecEnv with one environment")
    env = envs[0].unwrapped
    if not isinstance(env, MergeEnv):
        raise RuntimeError(f"expected MergeEnv, got {type(env).__name__}")
    return env


def evaluate_model(model, traffic: str, seeds: list[int], bar=None) -> tuple[dict, list[dict]]:
    """Deterministic evaluation of the model's current actor on ``seeds``, in this process (``bar``: a progress bar
    to advance by each finished episode).

    libsumo allows one simulation per process, so this borrows the training env's simulation; call it between
    training episodes only (see :class:`TrainingMonitor`) and then restore the training episode.
    """
    env = merge_env_of(model)
    t0 = time.perf_counter()
    rows = run_episodes(policy_from_sb3(model, env.obs_spec), traffic, seeds, sim=env.sim, weights=env.weights,
                        bar=bar)
    summary = summarize(rows)
    summary["wall_s"] = time.perf_counter() - t0
    return summary, rows


def restore_training_episode(model, expected_obs: np.ndarray | None = None) -> None:
    """Re-run the reset of the training env's current (just started) episode after an evaluation used its sim."""
    env = merge_env_of(model)
    snap = env.sim.reset(env.traffic, env.episode_seed)
    if expected_obs is not None:
        obs = build_observation(snap, env.obs_spec)
        if not np.array_equal(obs, np.asarray(expected_obs, dtype=np.float32)):
            raise RuntimeError("restoring the training episode after evaluation gave a different observation "
                               f"(episode seed {env.episode_seed}): the simulation is not reproducible")


class CsvLog:
    """Append rows to a CSV file (header written when the file is new), flushed on every row."""

    def __init__(self, path: Path, fields: list[str]):
        self.fields = fields
        new = not path.exists() or path.stat().st_size == 0
        self._f = path.open("a", newline="")
        self._w = csv.DictWriter(self._f, fieldnames=fields, extrasaction="ignore")
        if new:
            self._w.writeheader()
            self._f.flush()

    def write(self, row: dict) -> None:
        self._w.writerow({k: _fmt(row.get(k)) for k in self.fields})
        self._f.flush()

    def close(self) -> None:
        self._f.close()


def _fmt(v):
    if isinstance(v, float):
        return "" if math.isnan(v) else (repr(v) if math.isinf(v) else f"{v:.6g}")
    return v


def truncate_csv(path: Path, max_step: int) -> None:
    """Drop rows with step > max_step (a resumed run rewrites what came after its checkpoint)."""
    if not path.exists():
        return
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
        fields = list(rows[0]) if rows else None
    if fields is None:
        return
    keep = [r for r in rows if int(float(r["step"])) <= max_step]
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(keep)


class TrainingMonitor(BaseCallback):
    """Progress bar, training-episode CSV, periodic deterministic evaluation CSV, periodic checkpoints.

    Evaluations run at the first episode end after each ``eval_every`` boundary: the training env has then just
    been auto-reset, so the evaluation can borrow its simulation and the new episode is re-reset with its seed.
    """

    def __init__(self, cfg: TrainConfig, run_dir: Path, pbar, on_checkpoint: Callable[[int], None] | None = None,
                 episode_index: int = 0):
        super().__init__(verbose=0)
        self.cfg = cfg
        self.run_dir = run_dir
        self.pbar = pbar
        self.on_checkpoint = on_checkpoint
        self.episodes = CsvLog(run_dir / "train_episodes.csv", EPISODE_FIELDS)
        self.evals = CsvLog(run_dir / "eval.csv", EVAL_FIELDS)
        self.recent = collections.deque(maxlen=100)
        self.episode_index = episode_index
        self.episode_return = 0.0
        self.last_eval: dict | None = None
        self.seeds = eval_seeds(cfg.eval_episodes, cfg.eval_seed_base)

    def _on_training_start(self) -> None:
        n = self.num_timesteps
        self.next_eval = (n // self.cfg.eval_every + 1) * self.cfg.eval_every
        ce = self.cfg.checkpoint_every
        self.next_checkpoint = (n // ce + 1) * ce if ce else math.inf

    def _on_step(self) -> bool:
        self.pbar.update(1)
        self.episode_return += float(self.locals["rewards"][0])
        if self.num_timesteps >= self.next_checkpoint:
            if self.on_checkpoint is not None:
                self.on_checkpoint(self.num_timesteps)
            self.next_checkpoint += self.cfg.checkpoint_every
        if not self.locals["dones"][0]:
            return True
        info = self.locals["infos"][0]
        m = info.get("metrics", {})
        self.episode_index += 1
        self.episodes.write({"episode": self.episode_index, "step": self.num_timesteps, **m,
                             "return": self.episode_return})
        self.episode_return = 0.0
        self.recent.append(m.get("outcome", info.get("outcome")))
        if self.num_timesteps >= self.next_eval:
            self.run_eval(expected_obs=self.locals["new_obs"][0])
            while self.next_eval <= self.num_timesteps:
                self.next_eval += self.cfg.eval_every
        self._postfix()
        return True

    def run_eval(self, expected_obs=None) -> dict:
        summary, _ = evaluate_model(self.model, self.cfg.traffic, self.seeds)
        restore_training_episode(self.model, expected_obs)
        self.last_eval = {"step": self.num_timesteps, **summary}
        self.evals.write(self.last_eval)
        self.pbar.write(f"[eval] step {self.num_timesteps}: merge {summary['merge_rate']:.0%} "
                        f"crash {summary['crash_rate']:.0%} timeout {summary['timeout_rate']:.0%} "
                        f"|jerk| {summary['mean_abs_jerk']:.3f} ttm {summary['time_to_merge']:.1f}s "
                        f"return {summary['return']:.2f} ({summary['wall_s']:.1f}s)")
        return self.last_eval

    def _postfix(self) -> None:
        n = len(self.recent) or 1
        c = collections.Counter(self.recent)
        post = {"ep": self.episode_index, "merged": f"{c['merged'] / n:.0%}", "crashed": f"{c['crashed'] / n:.0%}",
                "timeout": f"{c['timed_out'] / n:.0%}"}
        if self.last_eval:
            post["eval_crash"] = f"{self.last_eval['crash_rate']:.0%}"
        self.pbar.set_postfix(post, refresh=False)

    def _on_training_end(self) -> None:
        self.episodes.close()
        self.evals.close()


# ---------------------------------------------------------------------------------------------------- plots
def _read_csv(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def _col(rows: list[dict], key: str) -> np.ndarray:
    return np.array([float(r[key]) if r.get(key) not in (None, "") else np.nan for r in rows], dtype=float)


def _rolling(x: np.ndarray, n: int = 100) -> np.ndarray:
    """Trailing mean over the last n values, ignoring NaNs."""
    out = np.full(len(x), np.nan)
    for i in range(len(x)):
        w = x[max(0, i - n + 1):i + 1]
        w = w[~np.isnan(w)]
        if len(w):
            out[i] = w.mean()
    return out


def plot_learning_curve(run_dir: Path, png: Path, title: str = "") -> Path:
    """2x2 figure: training outcome rates (last 100 episodes), eval rates, time to merge, jerk and return."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ep = _read_csv(run_dir / "train_episodes.csv")
    ev = _read_csv(run_dir / "eval.csv")
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    (a_train, a_eval), (a_ttm, a_jerk) = axes
    if ep:
        step = _col(ep, "step")
        outcome = [r["outcome"] for r in ep]
        for name, color in (("merged", "tab:green"), ("crashed", "tab:red"), ("timed_out", "tab:gray")):
            a_train.plot(step, _rolling(np.array([o == name for o in outcome], float)), color=color, label=name)
        a_ttm.plot(step, _rolling(_col(ep, "time_to_merge")), color="tab:blue", alpha=0.5, label="train (last 100)")
        a_jerk.plot(step, _rolling(_col(ep, "mean_abs_jerk")), color="tab:purple", alpha=0.5,
                    label="|jerk| train (last 100)")
    if ev:
        step = _col(ev, "step")
        a_eval.plot(step, _col(ev, "merge_rate"), "o-", color="tab:green", label="merge rate")
        a_eval.plot(step, _col(ev, "crash_rate"), "o-", color="tab:red", label="crash rate")
        a_eval.plot(step, _col(ev, "timeout_rate"), "o-", color="tab:gray", label="timeout rate")
        a_ttm.plot(step, _col(ev, "time_to_merge"), "o-", color="tab:blue", label="eval")
        a_jerk.plot(step, _col(ev, "mean_abs_jerk"), "o-", color="tab:purple", label="|jerk| eval")
        a_ret = a_jerk.twinx()
        a_ret.plot(step, _col(ev, "return"), "s--", color="tab:orange", label="return eval")
        a_ret.set_ylabel("episode return")
        a_ret.legend(loc="upper right", fontsize=8)
    final_path = run_dir / "final_eval.json"
    if final_path.exists():
        import json
        fe = json.loads(final_path.read_text())
        x = [fe.get("step", np.nan)]
        for key, color in (("merge_rate", "tab:green"), ("crash_rate", "tab:red"), ("timeout_rate", "tab:gray")):
            a_eval.plot(x, [fe.get(key) if fe.get(key) is not None else np.nan], "*", color=color, markersize=14)
        a_eval.plot([], [], "k*", label=f"final ({fe.get('episodes')} seeds)")
        a_ttm.plot(x, [fe.get("time_to_merge") if fe.get("time_to_merge") is not None else np.nan], "*",
                   color="tab:blue", markersize=14, label="final")
        a_jerk.plot(x, [fe.get("mean_abs_jerk")], "*", color="tab:purple", markersize=14, label="|jerk| final")
    a_train.set_title("training episodes (rate over last 100)")
    a_eval.set_title(f"deterministic evaluation ({ev[0]['episodes'] if ev else '?'} held-out seeds)")
    a_ttm.set_title("time to merge (s, merged episodes)")
    a_jerk.set_title("mean |jerk| (m/s^3)")
    for a in (a_train, a_eval):
        a.set_ylim(-0.02, 1.02)
    for a in axes.flat:
        a.grid(alpha=0.3)
        a.legend(loc="upper left", fontsize=8)
    for a in axes[1]:
        a.set_xlabel("training step")
    fig.suptitle(title or run_dir.name)
    fig.tight_layout()
    fig.savefig(png, dpi=80)
    plt.close(fig)
    return png
