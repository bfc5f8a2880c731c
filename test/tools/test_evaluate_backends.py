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
