"""Train the paper's DDPG merge policy on one traffic model and export the deployable artefact.

    source scripts/env.sh
    python scripts/train.py                                   # config/ddpg_default.yaml: heavy, DDPG, seed 0
    python scripts/train.py --traffic medium --seed 1 --total_steps 90000
    python scripts/train.py --resume runs/train/heavy-ddpg-s0  # latest checkpoint of that run (or a .zip)

Writes to runs/train/<traffic>-<algorithm>-s<seed>/ (or --output_dir):
    config.yaml             the resolved TrainConfig
    train_episodes.csv      one row per training episode (outcome, time to merge, |jerk|, return, ...)
    eval.csv                periodic deterministic evaluation on held-out seeds eval_seed_base + k
    checkpoints/            SB3 model_<step>.zip (+ replay_<step>.pkl with --save_replay_buffer true)
    final_eval.json         final evaluation of the exported actor (final_eval_episodes held-out seeds)
    final_eval_episodes.csv its per-episode rows
    artefact/               actor.pt + metadata.json: what the policy node loads (ddpg_policy.artefact)
    learning_curve.png
    run_summary.json        steps, wall time, steps/s, final evaluation
"""
from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")        # the machine is shared: one core per training process
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import csv  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import torch  # noqa: E402

from ddpg_policy.artefact import export_artefact, jsonable  # noqa: E402
from merge_offline.evaluate_rl import eval_seeds, write_rows_csv  # noqa: E402
from merge_offline.paths import checkout_relative  # noqa: E402
from merge_offline.train_config import (add_override_arguments, load_train_config, overrides_from_args,  # noqa: E402
                                      save_train_config)
from merge_offline.training import (ALGORITHM_CLASSES, TrainingMonitor, build_model, evaluate_model,  # noqa: E402
                                  make_env, plot_learning_curve, truncate_csv)
from merge_world.config import ConfigError  # noqa: E402
from merge_world.progress import progress  # noqa: E402
from sumo_bridge.scenario import traffic_model  # noqa: E402


def repo_root() -> Path:
    """The checkout these tools write into (its runs/ and models/): the working directory, as the README's commands
    run from the checkout root."""
    return Path.cwd()


def repo_relative(path) -> str:
    return checkout_relative(path, repo_root())


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default=None, help="YAML TrainConfig (default config/ddpg_default.yaml)")
    ap.add_argument("--resume", default=None, metavar="PATH",
                    help="SB3 checkpoint .zip, or a run folder (its latest checkpoint); continues that run")
    add_override_arguments(ap)
    return ap.parse_args(argv)


def find_checkpoint(path: Path) -> Path:
    if path.is_file():
        return path
    ckpts = sorted((path / "checkpoints").glob("model_*.zip"), key=lambda p: int(p.stem.split("_")[1]))
    if not ckpts:
        raise SystemExit(f"--resume: no checkpoints/model_*.zip under {path}")
    return ckpts[-1]


def last_episode_index(csv_path: Path) -> int:
    if not csv_path.exists():
        return 0
    with csv_path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    return int(rows[-1]["episode"]) if rows else 0


def main(argv=None) -> int:
    # ------------------------------------------------------------------ 1. configuration
    args = parse_args(argv)
    overrides = overrides_from_args(args)
    checkpoint = None
    config_file = args.config
    if args.resume:
        checkpoint = find_checkpoint(Path(args.resume))
        run_dir = checkpoint.parent.parent
        config_file = config_file or run_dir / "config.yaml"
        overrides.setdefault("output_dir", str(run_dir))
    try:
        cfg = load_train_config(config_file, overrides)
        traffic_model(cfg.traffic)
    except ConfigError as exc:
        print(f"configuration error: {exc}", file=sys.stderr)
        return 2
    run_dir = cfg.resolved_output_dir(repo_root())
    (run_dir / "checkpoints").mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(cfg.torch_threads)
    save_train_config(cfg, run_dir / "config.yaml")
    print(f"run folder {run_dir}\n{json.dumps(cfg.as_dict())}", flush=True)

    # ------------------------------------------------------------------ 2. environment and model
    env = make_env(cfg)
    if checkpoint is None:
        model = build_model(cfg, env)     # seeds torch/numpy, the action noise and the env's scenario sequence
        for name in ("train_episodes.csv", "eval.csv"):
            (run_dir / name).unlink(missing_ok=True)
    else:
        model = ALGORITHM_CLASSES[cfg.algorithm].load(checkpoint, env=env, device="cpu")
        model.learning_rate = cfg.learning_rate_schedule()
        model._setup_lr_schedule()
        replay = checkpoint.with_name(checkpoint.name.replace("model_", "replay_")).with_suffix(".pkl")
        if replay.exists():
            model.load_replay_buffer(replay)
        print(f"resumed {checkpoint} at step {model.num_timesteps}"
              f" ({'with' if replay.exists() else 'WITHOUT'} its replay buffer)", flush=True)
        model.set_random_seed(cfg.seed + model.num_timesteps)   # a fresh scenario sequence for the rest
        model._last_obs = None                                   # start a new episode in the new env
        for name in ("train_episodes.csv", "eval.csv"):
            truncate_csv(run_dir / name, model.num_timesteps)

    def save_checkpoint(step: int) -> None:
        model.save(run_dir / "checkpoints" / f"model_{step}.zip")
        if cfg.save_replay_buffer:
            model.save_replay_buffer(run_dir / "checkpoints" / f"replay_{step}.pkl")

    # ------------------------------------------------------------------ 3. train
    start_step = model.num_timesteps
    remaining = cfg.total_steps - start_step
    t0 = time.perf_counter()
    if remaining > 0:
        # redrawn twice a second: steps come by the hundred per second
        with progress(total=cfg.total_steps, initial=start_step, unit="step", mininterval=0.5,
                      desc=cfg.run_name()) as pbar:
            monitor = TrainingMonitor(cfg, run_dir, pbar, on_checkpoint=save_checkpoint,
                                      episode_index=last_episode_index(run_dir / "train_episodes.csv"))
            model.learn(remaining, callback=monitor, reset_num_timesteps=checkpoint is None)
    train_wall = time.perf_counter() - t0
    steps_done = model.num_timesteps - start_step
    save_checkpoint(model.num_timesteps)

    # ------------------------------------------------------------------ 4. final evaluation, artefact, plot
    t1 = time.perf_counter()
    with progress(total=cfg.final_eval_episodes, desc="final evaluation", leave=False) as bar:
        final, rows = evaluate_model(model, cfg.traffic, eval_seeds(cfg.final_eval_episodes, cfg.eval_seed_base),
                                     bar=bar)
    final = {"step": model.num_timesteps, **final}
    (run_dir / "final_eval.json").write_text(json.dumps(jsonable(final), indent=2) + "\n")
    write_rows_csv(rows, run_dir / "final_eval_episodes.csv")
    print(f"final evaluation ({final['episodes']} episodes, {time.perf_counter() - t1:.0f}s): "
          f"{json.dumps(jsonable(final))}", flush=True)

    export_artefact(model, run_dir / "artefact", meta={
        "algorithm": cfg.algorithm, "traffic_model": cfg.traffic, "seed": cfg.seed,
        "traffic_signature": traffic_model(cfg.traffic).signature(),
        "steps_trained": model.num_timesteps, "train_config": cfg.as_dict(),
        "observation_spec": env.unwrapped.obs_spec, "final_eval": final})
    plot_learning_curve(run_dir, run_dir / "learning_curve.png",
                        title=f"{cfg.algorithm.upper()} {cfg.traffic} seed {cfg.seed}: {model.num_timesteps} steps")
    summary = {"run": cfg.run_name(), "steps": model.num_timesteps, "steps_this_run": steps_done,
               "train_wall_s": round(train_wall, 1),
               "train_steps_per_s": round(steps_done / train_wall, 1) if train_wall > 0 else None,
               "final_eval": final, "artefact": repo_relative(run_dir / "artefact")}
    (run_dir / "run_summary.json").write_text(json.dumps(jsonable(summary), indent=2) + "\n")
    print(f"done: {json.dumps(jsonable(summary))}", flush=True)
    env.close()
    return 0
