"""Evaluation at scale: episodes split over local worker processes or Ray tasks, one libsumo each.

Episode k uses scenario seed seed + k; results come back sorted by seed, so they are identical whatever the backend
and the worker count (test/tools/test_evaluate_backends.py). A progress bar passed in advances as episodes finish:
each episode in this process, each job's episodes as the job comes back from a worker (in completion order, which
the sort by seed makes irrelevant to the results).
"""
from __future__ import annotations

import multiprocessing as mp
import os
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool


_POOL_SIM = None   # a pool worker's simulation, started once per process (libsumo: one per process)
_POOL_AGENTS: dict = {}  # a pool worker's agents by (name, options): built once, not once per job
_POOL_INIT_ERROR: Exception | None = None   # why a pool worker could not start: raised by its jobs
EPISODES_PER_JOB = 8     # small jobs keep both workers busy to the end; the agent cache makes them cheap


# Pool workers fork from one forkserver that has imported these once (numba, OSQP, libsumo, torch: about 1.5 s a
# process), so each evaluation's pool, every cell of a reproduction, starts its workers without importing again.
# Imports only: no simulation, agent or thread exists in the server when it forks.
PRELOAD = ["sumo_bridge.simulation", "sumo_bridge.episodes", "merge_offline.agents", "ddpg_policy.artefact"]


def _pool_context():
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(PRELOAD)
    return ctx


def _init_pool_worker(environ: dict, path: list) -> None:
    """A forked worker takes the environment and sys.path of the evaluate() call (the forkserver has those of its
    own start, possibly an earlier call's), as a spawned one would, and torch the call's OMP_NUM_THREADS (1 unless set)."""
    global _POOL_SIM
    os.environ.clear()
    os.environ.update(environ)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    sys.path[:] = path
    if "torch" in sys.modules:   # preloaded: it read its thread count before this environment was set
        sys.modules["torch"].set_num_threads(max(1, int(os.environ["OMP_NUM_THREADS"] or 1)))
    from sumo_bridge.simulation import MergeSimulation
    global _POOL_INIT_ERROR
    try:
        _POOL_SIM = MergeSimulation()
    except Exception as exc:  # noqa: BLE001 - kept for the jobs to raise: a dying initializer breaks the pool
        _POOL_INIT_ERROR = exc   # with no word of why


def _run_seeds(sim, agent, traffic: str, seeds: list[int], first_seed: int, bar=None) -> list[dict]:
    from sumo_bridge.episodes import run_episode
    out = []
    for s in seeds:
        # episode ids by position in the evaluation (1 for the first seed), as the bridge numbers a run's episodes:
        # independent of which worker ran what before
        out.append(run_episode(sim, agent, traffic, s, episode_id=s - first_seed + 1))
        if bar is not None:
            bar.update(1)
    return out


def _worker(job: tuple[str, str, list[int], dict, int]) -> list[dict]:
    """One job in a worker process (pool or Ray). Agents are history-independent (each episode starts with
    agent.reset(), the planner keeps no state between plans), so one agent per process serves every job."""
    agent_name, traffic, seeds, options, first_seed = job
    if _POOL_INIT_ERROR is not None:
        raise _POOL_INIT_ERROR
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from merge_offline.agents import make_agent
    from sumo_bridge.simulation import MergeSimulation
    key = (agent_name, repr(sorted(options.items())))
    if key not in _POOL_AGENTS:
        _POOL_AGENTS[key] = make_agent(agent_name, **options)
    sim = _POOL_SIM or MergeSimulation()
    out = _run_seeds(sim, _POOL_AGENTS[key], traffic, seeds, first_seed)
    if sim is not _POOL_SIM:
        sim.close()
    return out


def evaluate(agent: str, traffic: str, episodes: int, seed: int, workers: int, options: dict | None = None,
             backend: str = "local", address: str | None = None, in_process: bool | None = None,
             bar=None) -> list[dict]:
    """Per-episode metric dicts sorted by seed: the same list whatever the backend and the worker count.

    Local backend: ``workers`` worker processes, or this process (``in_process``, the default for workers <= 1).
    ``bar``: a progress bar (merge_world.progress) to advance by each finished episode; the caller owns it (one bar
    can span several evaluations)."""
    seeds = list(range(seed, seed + episodes))
    options = options or {}
    chunks = max(1, min(len(seeds), max(workers * 8, -(-len(seeds) // EPISODES_PER_JOB))))
    jobs = [(agent, traffic, seeds[i::chunks], options, seed) for i in range(chunks)]
    if backend == "ray":
        results = _run_on_ray(jobs, workers, address, bar)
    elif backend != "local":
        raise ValueError(f"unknown backend {backend!r}: local or ray")
    elif in_process if in_process is not None else workers <= 1:
        from merge_offline.agents import make_agent
        from sumo_bridge.simulation import MergeSimulation
        sim = MergeSimulation()
        try:
            results = _run_seeds(sim, make_agent(agent, **options), traffic, seeds, seed, bar)
        finally:
            sim.close()
    else:
        # concurrent.futures, not multiprocessing.Pool: a worker that cannot start (or dies) raises
        # BrokenProcessPool here instead of being respawned forever
        with ProcessPoolExecutor(max(1, workers), mp_context=_pool_context(), initializer=_init_pool_worker,
                                 initargs=(dict(os.environ), list(sys.path))) as pool:
            # every job submitted at once, as pool.map does; taken as each finishes so the bar moves then
            futures, results = [pool.submit(_worker, job) for job in jobs], []
            try:
                for done in as_completed(futures):
                    part = done.result()
                    results += part
                    if bar is not None:
                        bar.update(len(part))
            except BrokenProcessPool as exc:
                raise RuntimeError(f"evaluation worker processes died or could not start ({exc}); run with "
                                   f"--workers 1 to see the error in this process") from exc
            finally:
                for f in futures:   # after an error, as pool.map does: jobs not yet started are dropped, not waited for
                    f.cancel()
    return sorted(results, key=lambda r: r["seed"])


def _require_ray_token_auth() -> None:
    """RAY_AUTH_MODE=token for the local Ray instance this process starts (and the servers it spawns), whatever the
    user's environment says: a RAY_AUTH_MODE=disabled (or any value but "token") is overridden, with one line."""
    mode = os.environ.get("RAY_AUTH_MODE")
    if mode == "token":
        return
    if mode is not None:
        print(f"evaluation: RAY_AUTH_MODE={mode!r} overridden to 'token': a local Ray instance is never started "
              f"without token authentication", file=sys.stderr, flush=True)
    os.environ["RAY_AUTH_MODE"] = "token"
    # the driver's RayConfig was read from the environment when ray was imported: without a refresh it would still
    # say "disabled" and fail to talk to its own (token-mode) GCS; Ray's own default-on path does the same
    # (ray/_private/authentication/authentication_token_setup.py _enable_token_auth)
    from ray._raylet import Config
    Config.initialize("")


def _run_on_ray(jobs: list, workers: int, address: str | None, bar=None) -> list[dict]:
    """Each job is a Ray task (one libsumo per worker process). address: an existing cluster, else a local one."""
    import ray

    from merge_world.progress import bars_set_aside
    started = not ray.is_initialized()
    if started:
        env = {"env_vars": {k: os.environ[k] for k in ("MERGE_CACHE_DIR", "PYTHONPATH", "MERGE_TRAFFIC_FILE",
                                                         "MERGE_SENSOR_MODEL", "LD_LIBRARY_PATH", "AMENT_PREFIX_PATH")
                            if k in os.environ}}
        if address:
            with bars_set_aside():   # Ray logs its start to stderr
                ray.init(address=address, runtime_env=env, log_to_driver=False)
        else:
            # A local instance: its servers cannot be bound to 127.0.0.1 in Ray 2.60 (ray.init maps a loopback node
            # address to the machine's address, ray/_private/services.py resolve_ip_for_localhost, called by
            # ray/_private/worker.py init for _node_ip_address; gcs_server and raylet listen on every interface),
            # so anyone who can reach this machine could submit tasks to it: never without token authentication.
            _require_ray_token_auth()
            with bars_set_aside():
                ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False, runtime_env=env)
    try:
        task = ray.remote(num_cpus=1)(_worker)
        pending, results = [task.remote(j) for j in jobs], []
        while pending:   # each task's episodes as it finishes (the caller sorts by seed), so the bar moves then
            done, pending = ray.wait(pending, num_returns=1)
            part = ray.get(done[0])
            results += part
            if bar is not None:
                bar.update(len(part))
        return results
    finally:
        if started:
            ray.shutdown()
