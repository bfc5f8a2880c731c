"""Evaluation results are identical whatever the backend (local processes, a local Ray instance) and worker count."""
from __future__ import annotations

from merge_supervisor.evaluation import evaluate


def test_same_results_for_1_and_2_workers_and_on_ray():
    args = ("st", "low", 4, 123)
    one = evaluate(*args, workers=1)
    two = evaluate(*args, workers=2)
    on_ray = evaluate(*args, workers=2, backend="ray")
    assert [r["seed"] for r in one] == [123, 124, 125, 126]
    assert one == two == on_ray
    assert len({r["initial_speed"] for r in one}) == 4  # four different episodes, not one repeated
    assert evaluate(*args, workers=1, in_process=False) == one   # one worker process


def test_a_worker_reuses_its_agent_with_the_same_results():
    """A worker process builds one agent and runs every job of its share with it (6 jobs on 2 workers here): the
    combined agent (RL + ST planner + Algorithm 1) must give what one agent per episode gives."""
    from merge_supervisor.agents import make_agent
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


def test_workers_that_cannot_start_raise_instead_of_hanging():
    """Spawned workers re-import the parent's __main__; from a script read on stdin they cannot (no such file), and
    each dies at start-up. multiprocessing.Pool respawned them forever; the evaluation must fail, with a message."""
    import subprocess
    import sys
    code = "from merge_supervisor.evaluation import evaluate\nevaluate('st', 'low', 4, 123, workers=2)\n"
    out = subprocess.run([sys.executable, "-"], input=code, capture_output=True, text=True, timeout=120)
    assert out.returncode != 0
    assert "evaluation worker processes died or could not start" in out.stderr, out.stderr[-2000:]
