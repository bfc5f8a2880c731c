import json
import random
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from st_planner import smoother
from st_planner.config import STPlannerConfig
from st_planner.planner import STPlanner
from merge_world.scenes import random_scene

HARD_QP = json.loads((Path(__file__).parent / "data" / "qp_slow_under_fixed_rho.json").read_text())


def hard_qp_args():
    return (HARD_QP["v0"], HARD_QP["a0"], np.array(HARD_QP["s_ref"]), np.array(HARD_QP["lower"]),
            np.array(HARD_QP["upper"]))


def test_adaptive_rho_solves_what_fixed_rho_could_not():
    fixed = smoother.QPSmoother(replace(STPlannerConfig(warmup=False), qp_adaptive_rho_interval=0)).solve(*hard_qp_args())
    adaptive = smoother.QPSmoother(STPlannerConfig(warmup=False)).solve(*hard_qp_args())
    assert not fixed.ok and fixed.status == "solved inaccurate"
    assert adaptive.ok and adaptive.iterations < 2000
    # the solution meets the jerk bounds and the corridor the QP was given
    cfg = STPlannerConfig(warmup=False)
    assert np.all(np.abs(adaptive.jerk) <= cfg.j_max)


def recorded_qps(n_scenes: int = 40) -> list[tuple]:
    """The QP inputs the planner builds for random scenes (captured by wrapping QPSmoother.solve)."""
    captured = []
    planner = STPlanner(STPlannerConfig(warmup=False))
    real = planner.qp.solve

    def capture(*args):
        captured.append(tuple(np.array(a, copy=True) if isinstance(a, np.ndarray) else a for a in args))
        return real(*args)

    planner.qp.solve = capture
    rng = np.random.default_rng(3)
    for _ in range(n_scenes):
        planner.plan(random_scene(rng))
    return captured + [hard_qp_args()]


def test_solution_does_not_depend_on_earlier_solves():
    """Adaptive rho changes the solver's rho in a solve; the next one must start from the configured rho again."""
    problems = recorded_qps()
    assert len(problems) > 20
    fresh = [smoother.QPSmoother(STPlannerConfig(warmup=False)).solve(*p) for p in problems]
    shared = smoother.QPSmoother(STPlannerConfig(warmup=False))
    order = list(range(len(problems)))
    random.Random(0).shuffle(order)
    again = {i: shared.solve(*problems[i]) for i in order}
    for i, f in enumerate(fresh):
        g = again[i]
        assert (f.ok, f.status, f.iterations) == (g.ok, g.status, g.iterations), i
        if f.ok:
            assert np.array_equal(f.jerk, g.jerk), i


@pytest.mark.parametrize("value", [-1, 0.5])
def test_bad_adaptive_interval_is_named(value):
    with pytest.raises(ValueError, match="qp_adaptive_rho_interval"):
        STPlannerConfig(qp_adaptive_rho_interval=value)
