"""Evaluation results are identical whatever the backend (local processes, a local Ray instance) and worker count."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from merge_offline.evaluation import evaluate


ARGS = ("st", "low", 4, 123)


def test_same_results_for_1_and_2_workers():
    one = evaluate(*ARGS, workers=1)
    two = evaluate(*ARGS, workers=2)
    assert [r["seed"] for r in one] == [123, 124, 125, 126]
    assert one == two
    assert len({r["initial_speed"] for r in one}) == 4  # four different episodes, not one repeated
    assert evaluate(*ARGS, workers=1, in_process=False) == one   # one worker process


@pytest.mark.slow   # starting a local Ray instance is most of it
def test_same_results_on_ray():
    assert evaluate(*ARGS, workers=2, backend="ray") == evaluate(*ARGS, workers=1)


def test_a_worker_reuses_its_agent_with_the_same_results():
    """A worker process builds one agent and runs every job of its share with it (6 jobs on 2 workers here): the
    combined agent (RL + ST planner + Algorithm 1) must give what one agent per episode gives."""
    from merge_offline.agents import make_agent
    from sumo_bridge.episodes import run_episode
    from sumo_bridge.simulation import MergeSimulation
    pooled = evaluate("combined", "heavy", 6, 40, workers=2, options={"trained_on": "heavy"})
    sim = MergeSimulation()
    try:
        fresh = [run_episode(sim, make_agent("combined", trained_on="heavy"), "heavy", s, episode_id=s - 40 + 1)
                 for s in range(40, 46)]
    finally:
        sim.close()
    assert pooled == fresh


def test_workers_take_the_callers_environment_and_fail_loudly_when_they_cannot_start(tmp_path, monkeypatch):
    """Workers fork from a forkserver started by an earlier evaluation, with that moment's environment; each must
    use the environment of its own evaluate() call, as a spawned process would. Here the call's MERGE_CACHE_DIR is a
    file, so every worker fails to build the network at start-up: the evaluation must raise the workers' own error
    (multiprocessing.Pool respawned such workers forever; a dying initializer said only that the workers died)."""
    import pytest
    evaluate("st", "low", 2, 123, workers=2)   # the forkserver is up, with the test session's environment
    not_a_dir = tmp_path / "cache"
    not_a_dir.write_text("")
    monkeypatch.setenv("MERGE_CACHE_DIR", str(not_a_dir))
    with pytest.raises(FileExistsError, match="cache"):
        evaluate("st", "low", 2, 123, workers=2)
    monkeypatch.undo()
    assert len(evaluate("st", "low", 2, 123, workers=2)) == 2   # the next call's workers start again


def test_a_local_ray_instance_keeps_token_authentication():
    """A user's RAY_AUTH_MODE=disabled is overridden, with one line, before a local Ray instance starts: its servers
    listen on every interface (a fresh process: Ray's configuration is read once per process)."""
    code = ("import os; from merge_offline.evaluation import _require_ray_token_auth; "
            "from ray._raylet import AuthenticationMode, get_authentication_mode; _require_ray_token_auth(); "
            "print(os.environ['RAY_AUTH_MODE'], get_authentication_mode() == AuthenticationMode.TOKEN)")
    for mode, overridden in (("disabled", 1), ("token", 0)):
        out = subprocess.run([sys.executable, "-c", code], env={**os.environ, "RAY_AUTH_MODE": mode},
                             capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        assert out.stdout.split() == ["token", "True"], out.stdout
        assert out.stderr.count("overridden to 'token'") == overridden, out.stderr
