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


def test_workers_that_cannot_start_raise_instead_of_hanging():
    """Spawned workers re-import the parent's __main__; from a script read on stdin they cannot (no such file), and
    each dies at start-up. multiprocessing.Pool respawned them forever; the evaluation must fail, with a message."""
    import subprocess
    import sys
    code = "from merge_supervisor.evaluation import evaluate\nevaluate('st', 'low', 4, 123, workers=2)\n"
    out = subprocess.run([sys.executable, "-"], input=code, capture_output=True, text=True, timeout=120)
    assert out.returncode != 0
    assert "evaluation worker processes died or could not start" in out.stderr, out.stderr[-2000:]
