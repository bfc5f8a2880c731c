"""Pick the best seed per traffic model from runs/train/ and ship its artefact under models/<traffic>/.

    source scripts/env.sh
    python scripts/select_models.py                     # every traffic model with finished runs
    python scripts/select_models.py --traffic heavy     # just one
    python scripts/select_models.py --dry-run           # print the ranking, copy nothing
    python scripts/select_models.py --runs runs/train/w2_0.1-150k --new-recipe   # runs of another recipe
    python scripts/select_models.py --traffic fast --eval-episodes 1000   # score on 1000 held-out seeds, not 200
    python scripts/select_models.py --runs R --new-recipe --eval-episodes 1000 --combined-episodes 200
        # rank by the product's targets on held-out seeds, then by Algorithm 1 over each candidate against ST

Candidates: finished runs runs/train/<traffic>-<algorithm>-s<seed>/ (run_summary.json, artefact/, final_eval.json),
and the model shipped now in models/<traffic>/ (its run folder may be gone: runs/ is not kept in git), scored by the
numbers in its selection.json; earlier candidates whose runs are gone stay in the record, marked unavailable.
Score: the final deterministic evaluation of the exported actor (final_eval.json: the same held-out scenario
seeds eval_seed_base + k for every run; with --eval-episodes N, an evaluation of the artefact on N such seeds, run
here and cached in the run folder as selection_eval_n<N>.json: 200 episodes cannot tell a 0.5% crash rate from
1.5%), ranked by
    1. failure rate = crash rate + timeout rate (= 1 - merge rate; the paper's runs never time out, so this is
       its crash rate, but a policy that avoids crashes by never merging must not win),
    2. crash rate,
    3. mean time to merge (merged episodes), 4. mean |jerk|, 5. lower seed.
With --combined-episodes M (the policy ships inside the combined agent), ranked instead by
    1. the number of the product's targets missed on held-out seeds: the RL policy's failure rate <= 1%, its mean
       |jerk| and time to merge below ST's on the same N seeds; Algorithm 1 over it with no failure, its mean |jerk|
       and time to merge below ST's on the same M seeds (ST's episodes cached in --runs as st_reference_*.json),
    2. the RL failure rate if above 1% (0 within it), 3. the combined failure rate,
    4. combined mean |jerk| / ST's + combined time to merge / ST's, 5. lower seed.
Copied into models/<traffic>/ (kept small, no checkpoints or replay buffers): actor.pt, metadata.json,
config.yaml, train_episodes.csv, eval.csv, final_eval.json, final_eval_episodes.csv, learning_curve.png,
run_summary.json, and selection.json (every candidate's score). models/README.md is regenerated.
"""
from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
from pathlib import Path

from ddpg_policy.artefact import ACTOR_FILE, META_FILE, jsonable, load_policy
from merge_offline.paper_tables import planner_hash
from merge_offline.paths import checkout_relative
from merge_world.cli import at_least
from merge_world.progress import progress
from merge_world.seeds import guard_test_range

TRAFFIC_ORDER = ("heavy", "medium", "moderate", "low", "fast")
RUN_FILES = ("config.yaml", "train_episodes.csv", "eval.csv", "final_eval.json", "final_eval_episodes.csv",
             "learning_curve.png", "run_summary.json")
MAX_FOLDER_BYTES = 3 * 1024 * 1024


def _num(x, default=math.inf) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return default
    return default if math.isnan(v) else v


def trained_with(folder: Path, field: str):
    """A TrainConfig field of a run, from its resolved config.yaml (read with the project's YAML loader); a config
    written before the field existed was trained with its default."""
    from merge_offline.train_config import TrainConfig
    from merge_world.config import parse_yaml
    cfg = folder / "config.yaml"
    return ((parse_yaml(cfg.read_text()) or {}) if cfg.is_file() else {}).get(field, getattr(TrainConfig, field))


def eval_seed_base(run: Path) -> int:
    return int(trained_with(run, "eval_seed_base"))


CACHE_NAMES = {"rl": "selection_eval_n{}.json", "combined": "selection_combined_n{}.json"}


def held_out_evaluation(run: Path, traffic: str, episodes: int, workers: int, agent: str = "rl") -> dict:
    """The run's artefact (``agent`` "rl": alone; "combined": under Algorithm 1) on ``episodes`` held-out seeds
    eval_seed_base + k (its config's), cached in the run folder."""
    cache = run / CACHE_NAMES[agent].format(episodes)
    if cache.is_file():
        return json.loads(cache.read_text())
    from merge_offline.evaluation import evaluate
    from sumo_bridge.metrics import summarize
    base = eval_seed_base(run)
    guard_test_range(f"select_models ({run})", base, episodes, decides=True)   # the selection rule decides
    # a bar per evaluation, gone when it ends: the ranking lines print between evaluations
    with progress(total=episodes, desc=f"{run.name}: {agent} on {episodes} held-out seeds", leave=False) as bar:
        rows = evaluate(agent, traffic, episodes, base, workers, options={"model_dir": str(run / "artefact")},
                        bar=bar)
    out = {"episodes": episodes, "seeds": f"{base}..{base + episodes - 1}", **summarize(rows)}
    cache.write_text(json.dumps(jsonable(out), indent=2) + "\n")
    return out


def repo_root() -> Path:
    """The checkout these tools write into (its runs/ and models/): the working directory, as the README's commands
    run from the checkout root."""
    return Path.cwd()


def repo_relative(path) -> str:
    return checkout_relative(path, repo_root())


def st_reference(runs_dir: Path, traffic: str, episodes: int, base: int, workers: int) -> list[dict]:
    """ST's episodes on the held-out seeds base..base + episodes - 1, cached in the runs folder per planner
    configuration (a prefix of a longer cached evaluation serves too: episode k depends only on its seed)."""
    stem = f"st_reference_{traffic}_s{base}_p{planner_hash('st')}_n"
    for f in sorted(runs_dir.glob(stem + "*.json"), key=lambda f: int(f.stem.rsplit("_n", 1)[1])):
        if int(f.stem.rsplit("_n", 1)[1]) >= episodes:
            return json.loads(f.read_text())[:episodes]
    from merge_offline.evaluation import evaluate
    guard_test_range("select_models (ST reference)", base, episodes, decides=True)
    with progress(total=episodes, desc=f"ST reference on {episodes} held-out seeds ({traffic})", leave=False) as bar:
        rows = evaluate("st", traffic, episodes, base, workers, bar=bar)
    (runs_dir / f"{stem}{episodes}.json").write_text(json.dumps(jsonable(rows)) + "\n")
    return rows


def crash_first_score(s: dict, seed: int) -> list[float]:
    """The default ranking: failure rate, crash rate, time to merge, mean |jerk|, seed (lower: better)."""
    return [_failure(s), _num(s.get("crash_rate")), _num(s.get("time_to_merge")), _num(s.get("mean_abs_jerk")), seed]


def _failure(s: dict) -> float:
    return _num(s.get("crash_rate")) + _num(s.get("timeout_rate"), 0.0)


def targets_missed(rl: dict, st_rl: dict, comb: dict, st_comb: dict) -> int:
    """How many of the product's targets a candidate misses on held-out seeds: RL alone with a
    failure rate <= 1% and lower mean |jerk| and time to merge than ST on the same seeds; Algorithm 1 over it
    with no failure and lower mean |jerk| and time to merge than ST on the same seeds."""
    def not_better(s, st):
        return sum(_num(s.get(k)) >= _num(st.get(k), -math.inf) for k in ("mean_abs_jerk", "time_to_merge"))
    return int(_failure(rl) > 0.01) + not_better(rl, st_rl) + int(_failure(comb) > 0) + not_better(comb, st_comb)


def combined_score(rl: dict, comb: dict, st_rl: dict, st_comb: dict) -> list[float]:
    """1. the targets missed on held-out seeds (``targets_missed``), 2. the RL policy's own failure rate if above
    the 1% target (0 within it), 3. the combined agent's failure rate, 4. its mean |jerk| and time to merge
    relative to ST's on the same seeds, summed (lower: better)."""
    rel = _num(comb.get("mean_abs_jerk")) / _num(st_comb.get("mean_abs_jerk")) + \
        _num(comb.get("time_to_merge")) / _num(st_comb.get("time_to_merge"))
    return [targets_missed(rl, st_rl, comb, st_comb), _failure(rl) if _failure(rl) > 0.01 else 0.0,
            _failure(comb), rel]


def candidates(runs_dir: Path, traffic: str, algorithm: str, models_dir: Path, new_recipe: bool = False,
               eval_episodes: int = 0, workers: int = 2, combined_episodes: int = 0) -> list[dict]:
    out = []
    st_refs: dict[tuple[int, int], tuple[dict, dict]] = {}   # (seed base, RL episodes) -> ST for RL, for combined
    for run in sorted(runs_dir.glob(f"{traffic}-{algorithm}-s*")):
        summary_path, final_path = run / "run_summary.json", run / "final_eval.json"
        if not (summary_path.is_file() and final_path.is_file() and (run / "artefact" / META_FILE).is_file()):
            # a training still running, or one that has written its final evaluation but not yet its summary
            print(f"{traffic}: {run.name}: skipped, unfinished (needs run_summary.json, final_eval.json and "
                  f"artefact/{META_FILE})")
            continue
        summary = json.loads(summary_path.read_text())
        final = json.loads(final_path.read_text())
        if eval_episodes:
            final = held_out_evaluation(run, traffic, eval_episodes, workers)
        meta = json.loads((run / "artefact" / META_FILE).read_text())
        out.append({
            "run": run.name, "path": repo_relative(run), "seed": int(meta.get("seed", -1)), "steps": summary.get("steps"),
            "train_steps_per_s": summary.get("train_steps_per_s"), "eval_episodes": final.get("episodes"),
            "merge_rate": final.get("merge_rate"), "crash_rate": final.get("crash_rate"),
            "timeout_rate": final.get("timeout_rate"), "time_to_merge": final.get("time_to_merge"),
            "mean_abs_jerk": final.get("mean_abs_jerk"), "return": final.get("return"),
            "score": crash_first_score(final, int(meta.get("seed", 0))),
        })
        if combined_episodes:
            from sumo_bridge.metrics import summarize
            comb = held_out_evaluation(run, traffic, combined_episodes, workers, "combined")
            n_rl, base = int(final.get("episodes") or 0), eval_seed_base(run)
            if (base, n_rl) not in st_refs:   # one read and summary per seed base, not one per candidate
                st_rows = st_reference(runs_dir, traffic, max(n_rl, combined_episodes), base, workers)
                st_refs[base, n_rl] = summarize(st_rows[:n_rl]), summarize(st_rows[:combined_episodes])
            st_rl, st_comb = st_refs[base, n_rl]
            out[-1].update({f"combined_{k}": comb.get(k) for k in ("episodes", "crash_rate", "timeout_rate",
                                                                  "mean_abs_jerk", "time_to_merge")})
            out[-1].update({f"st_{k}": st_comb.get(k) for k in ("mean_abs_jerk", "time_to_merge")})
            out[-1].update({f"st_rl_{k}": st_rl.get(k) for k in ("mean_abs_jerk", "time_to_merge")})
            out[-1]["score"] = combined_score(final, comb, st_rl, st_comb) + [int(meta.get("seed", 0))]
    if not new_recipe:
        out += earlier_candidates(models_dir / traffic, {c["run"] for c in out})
    out.sort(key=lambda c: (not c.get("available", True), c["score"]))
    return out


def earlier_candidates(shipped: Path, present: set[str]) -> list[dict]:
    """The candidates of the previous selection whose runs are not under runs/ any more (runs/ is not kept in git):
    the shipped one competes again from its models/ folder; the others stay in the record, not shippable."""
    sel = shipped / "selection.json"
    if not sel.is_file():
        return []
    prev = json.loads(sel.read_text())
    out = []
    for c in prev.get("candidates", []):
        if c["run"] in present:
            continue
        # scored again by this (crash-first) rule from its recorded figures: the record may hold another rule's
        # scores (--combined-episodes), which do not compare with these
        c = dict(c, score=crash_first_score(c, int(c.get("seed", 0))))
        if c["run"] == prev.get("chosen") and (shipped / META_FILE).is_file():
            c.update(path=repo_relative(shipped), available=True)
        else:
            c["available"] = False
        out.append(c)
    return out


def ship(best: dict, ranked: list[dict], dest: Path, eval_episodes: int = 0, combined_episodes: int = 0) -> None:
    run = repo_root() / best["path"]
    tmp = dest.with_name(dest.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    artefact = run / "artefact" if (run / "artefact").is_dir() else run   # a run folder, or the shipped folder
    for name in (ACTOR_FILE, META_FILE):
        shutil.copy2(artefact / name, tmp / name)
    meta = json.loads((tmp / META_FILE).read_text())
    if "traffic_signature" not in meta:   # a run trained before artefacts recorded it: the traffic switch needs it
        from sumo_bridge.scenario import traffic_model
        meta["traffic_signature"] = traffic_model(meta["traffic_model"]).signature()
        (tmp / META_FILE).write_text(json.dumps(meta, indent=2) + "\n")
    extra = tuple(CACHE_NAMES[agent].format(n) for agent, n in (("rl", eval_episodes), ("combined", combined_episodes))
                  if n)
    for name in RUN_FILES + extra:
        if (run / name).exists():
            shutil.copy2(run / name, tmp / name)
    summary = json.loads((tmp / "run_summary.json").read_text())
    summary["artefact"] = repo_relative(summary.get("artefact", run / "artefact"))
    (tmp / "run_summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    scored_on = (f"{CACHE_NAMES['rl'].format(eval_episodes)} ({eval_episodes} held-out seeds eval_seed_base + k)"
                 if eval_episodes else "final_eval.json (held-out seeds eval_seed_base + k)")
    rule = ("min (crash_rate + timeout_rate, crash_rate, time_to_merge, mean_abs_jerk, seed) on " + scored_on
            if not combined_episodes else
            f"min (targets missed: RL failure rate <= 1% and RL mean |jerk| and time to merge below ST's on "
            f"{scored_on}, Algorithm 1 over the candidate (selection_combined_n{combined_episodes}.json, "
            f"{combined_episodes} held-out seeds) with no failure and mean |jerk| and time to merge below ST's on "
            f"the same seeds; then the RL failure rate if > 1% else 0; the combined failure rate; combined mean "
            f"|jerk| / ST's + combined time to merge / ST's; seed)")
    selection = {"rule": rule,
                 "chosen": best["run"], "candidates": ranked}
    (tmp / "selection.json").write_text(json.dumps(jsonable(selection), indent=2) + "\n")
    load_policy(tmp)  # verify hash, spec and shapes before replacing what is shipped
    size = sum(p.stat().st_size for p in tmp.iterdir())
    if size > MAX_FOLDER_BYTES:
        print(f"warning: {dest} is {size / 1e6:.1f} MB (> 3 MB)", file=sys.stderr)
    shutil.rmtree(dest, ignore_errors=True)
    tmp.rename(dest)


def _f(x, fmt):
    v = _num(x, math.nan)
    return "-" if math.isnan(v) else format(v, fmt)


README_HEAD = """\
# Shipped DDPG merge policies

One folder per traffic model (src/sumo_bridge/config/traffic_models.yaml). Each holds the deployable artefact
(`actor.pt` + `metadata.json`, loaded by `ddpg_policy.artefact.load_policy(folder)` with torch alone; the metadata's
`traffic_signature` is the training traffic the traffic switch matches) and the
training record of the seed that was selected: `config.yaml` (the resolved `TrainConfig`), `train_episodes.csv`,
`eval.csv` (periodic deterministic evaluation), `final_eval.json` + `final_eval_episodes.csv` (evaluation of the
shipped actor), `learning_curve.png`, `run_summary.json` and `selection.json` (every seed's score).
This file is regenerated by `scripts/select_models.py`.

## How they were trained

    source scripts/env.sh
    RUNS=runs/train/w2_0.1-150k STEPS=150000 TRAIN_ARGS="--reward_per_step 0.1" SELECT_ARGS=--new-recipe \\
      nohup scripts/train_all.sh > runs/train/train_all.log 2>&1 &

`scripts/train_all.sh` runs, one process at a time, for each seed and traffic model:

    python scripts/train.py --traffic <traffic> --seed <seed> --total_steps 150000 --reward_per_step 0.1

Fast traffic also had candidates with w2 = 0.2 (`--reward_per_step 0.2`, 150k steps for seeds 0 and 1, 200k
steps, `--total_steps 200000`, for seeds 2 and 3). After every run, `python scripts/select_models.py --runs runs/train/w2_0.1-150k --new-recipe --traffic
<traffic>` (the per-run values are in the `steps` and `w2` columns below and in each `config.yaml`). Everything
else is `src/merge_offline/config/ddpg_default.yaml` (the paper's DDPG implementation): stable-baselines3 DDPG, discount 0.98, Adam
learning rate 2e-4 with cosine decay to 0 over the run, batch 100, polyak 0.005, replay 1e6, 5000 warm-up steps,
Gaussian exploration noise of std 0.5 m/s^3 on the jerk, actor and critic 400-300 ReLU, one gradient step per
0.2 s tick, observation = the paper's 20 scaled components (`PAPER_SPEC`), reward r = w1 s - w2 - w3 u^2 with
the paper's w1 = 10 and w3 = 0.02.

Differences from the authors' run, all deliberate or forced:
- **Time penalty w2 = 0.1 per tick, 5x the paper's 0.02.** With the paper's w2 and this budget the policies were
  smooth and safe but merged about 3 s later than our ST planner (docs/training.md: the reward experiments).
- **Far fewer steps.** The authors trained 1e6 steps and then 1e6 more at lr 2e-5; here a run has 150k steps
  (about 30 min on a free core of the shared 2-core machine). Expect higher crash rates than the paper's 0.2-3 %.
- **Exploration noise.** std 0.5 m/s^3 as specified for this project (0.1 in SB3's [-1, 1] action space).
  The authors' autonomous-learning-library scales its `noise` by half the action range, so their "0.5" is
  probably 2.5 m/s^3; `--exploration_sigma 2.5` reproduces that.
- **Warm-up.** SB3 fills the first `learning_starts` transitions with uniformly random jerks; the authors' library
  acts with the (untrained) policy plus noise.
- **No time feature** (20 inputs, the paper's, not their code's 21); episode timeouts are treated as truncation.

## Selection rule

Per traffic model, among the finished seeds, the one with the best **held-out evaluation** of its exported actor
(deterministic policy on the same scenario seeds 10_000_000 + k for every run: k < 1000 with
`select_models.py --eval-episodes 1000`, cached as `selection_eval_n1000.json`, else `final_eval.json`'s k < 200;
training scenarios are drawn at random from [0, 2^62), the paper tables use 1_000_000 + k), ranked by
1. failure rate = crash rate + timeout rate (= 1 - merge rate; it is the paper's crash rate whenever nothing
   times out, but it keeps a policy that avoids crashes by never merging from winning),
2. crash rate, 3. mean time to merge (merged episodes), 4. mean |jerk|, 5. the lower seed.

The policy ships inside the combined agent, so the selection that shipped these models
(`select_models.py --new-recipe --eval-episodes 1000 --combined-episodes 200`) ranks instead by the product's
targets on held-out seeds: first the number missed of (RL failure rate <= 1%; RL mean |jerk| and time to merge
below ST's on the same 1000 seeds; Algorithm 1 over the candidate with no failure and mean |jerk| and time to
merge below ST's on the same 200 seeds), then the RL failure rate above 1%, the combined failure rate, and combined
|jerk| / ST's + combined time to merge / ST's. Each `selection.json` states the rule it used (`rule`) and every
candidate's figures and score.

## Results (held-out evaluation of the shipped actor; the `episodes` column says which)

| traffic | seed | steps | w2 | episodes | crash | timeout | merge | mean abs jerk (m/s^3) | time to merge (s) | seeds considered |
|---|---|---|---|---|---|---|---|---|---|---|
"""


def reward_per_step(folder: Path) -> str:
    """w2 of the shipped model, from its resolved training config."""
    return f"{trained_with(folder, 'reward_per_step'):g}" if (folder / "config.yaml").is_file() else "-"


def write_readme(models_dir: Path) -> None:
    lines = [README_HEAD]
    for traffic in TRAFFIC_ORDER + tuple(sorted({p.name for p in models_dir.iterdir() if p.is_dir()}
                                               - set(TRAFFIC_ORDER))):
        sel = models_dir / traffic / "selection.json"
        if not sel.is_file():
            continue
        s = json.loads(sel.read_text())
        best = next(c for c in s["candidates"] if c["run"] == s["chosen"])
        # a run by its name after "<traffic>-<algorithm>-" (s3-w2_0.2-200k): two runs can share a seed
        seeds = ", ".join(f"{c['run'].split('-', 2)[-1]}: crash {_f(c['crash_rate'], '.1%')}, "
                          f"ttm {_f(c['time_to_merge'], '.1f')}"
                          for c in sorted(s["candidates"], key=lambda c: (c["seed"], c["run"])))
        lines.append(f"| {traffic} | {best['seed']} | {best['steps']} | {reward_per_step(models_dir / traffic)} | "
                     f"{best['eval_episodes']} | "
                     f"{_f(best['crash_rate'], '.1%')} | {_f(best['timeout_rate'], '.1%')} | "
                     f"{_f(best['merge_rate'], '.1%')} | {_f(best['mean_abs_jerk'], '.3f')} | "
                     f"{_f(best['time_to_merge'], '.1f')} | {seeds} |\n")
    lines.append("\nTraffic models not listed have no finished run yet.\n")
    (models_dir / "README.md").write_text("".join(lines))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=Path, default=Path("runs/train"))
    ap.add_argument("--models", type=Path, default=Path("models"))
    ap.add_argument("--algorithm", default="ddpg")
    ap.add_argument("--traffic", action="append", help="traffic model(s) to select (default: all found)")
    ap.add_argument("--dry-run", action="store_true")
    ap.add_argument("--eval-episodes", type=at_least(0), default=0,
                    help="score every candidate on this many held-out seeds (default: its final_eval.json, 200)")
    ap.add_argument("--combined-episodes", type=at_least(0), default=0,
                    help="rank by Algorithm 1 over each candidate on this many held-out seeds, against ST on the "
                         "same seeds (the policy ships inside the combined agent); the RL failure rate only "
                         "has to meet the 1%% target")
    ap.add_argument("--workers", type=at_least(1), default=2, help="evaluation worker processes")
    ap.add_argument("--new-recipe", action="store_true",
                    help="the runs under --runs follow a new training recipe: the shipped model and its earlier "
                         "candidates do not compete (their record in selection.json is replaced)")
    args = ap.parse_args(argv)
    if args.combined_episodes and not args.new_recipe:
        ap.error("--combined-episodes needs --new-recipe: the earlier candidates' records have no combined evaluation")
    traffics = args.traffic or [t for t in TRAFFIC_ORDER]
    args.models.mkdir(parents=True, exist_ok=True)
    for traffic in traffics:
        ranked = candidates(args.runs, traffic, args.algorithm, args.models, args.new_recipe, args.eval_episodes,
                            args.workers, args.combined_episodes)
        if not ranked:
            print(f"{traffic}: no finished {args.algorithm} runs under {args.runs}")
            continue
        for c in ranked:
            print(f"{traffic}: {c['run']:<22} steps {c['steps']} crash {_f(c['crash_rate'], '.1%')} "
                  f"timeout {_f(c['timeout_rate'], '.1%')} ttm {_f(c['time_to_merge'], '.1f')} "
                  f"|jerk| {_f(c['mean_abs_jerk'], '.3f')}"
                  + (f"; combined: crash {_f(c['combined_crash_rate'], '.1%')} |jerk| "
                     f"{_f(c['combined_mean_abs_jerk'], '.3f')} (ST {_f(c['st_mean_abs_jerk'], '.3f')}) ttm "
                     f"{_f(c['combined_time_to_merge'], '.2f')} (ST {_f(c['st_time_to_merge'], '.2f')})"
                     if "combined_episodes" in c else ""))
        best = ranked[0]
        if not best.get("available", True):
            print(f"{traffic}: no shippable candidate")
            continue
        print(f"{traffic}: -> {best['run']}")
        if not args.dry_run:
            ship(best, ranked, args.models / traffic, args.eval_episodes, args.combined_episodes)
    if not args.dry_run:
        write_readme(args.models)
    return 0
