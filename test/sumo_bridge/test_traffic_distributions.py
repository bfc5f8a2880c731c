"""Realised traffic: headways per traffic model and the ego's start speed follow the paper's uniform distributions.

The paper (Section VII): highway cars at a fixed speed, "spaced uniformly at random from 1.2 to 2.0 seconds apart"
(heavy; other models shift the range or the speed), and the ego "introduced at a random initial speed between 5 and
25 m/s". Headways must be continuous (not quantised to the 0.2 s tick) and SUMO's Krauss drivers must carry them
without braking, both for the cars pre-placed at reset and for the stream entering at the highway's upstream end.
"""
from __future__ import annotations

import numpy as np
import pytest

from sumo_bridge.simulation import EGO, Outcome
from sumo_helpers import highway_ids, ks_limit, ks_uniform

MODELS = ("heavy", "medium", "low", "moderate", "fast")
SEEDS = range(8)
DETECTOR_X = -300.0   # m: 300 m upstream of the merge node, far from the ego (which stops on the ramp)
DETECT_TIME = 60.0    # s: long enough that cars which entered at the highway's start (x = -500) cross it too
TOL = 0.05            # s: allowed excursion beyond [headway_min, headway_max]


def _check_uniform_headways(gaps, lo: float, hi: float, what: str) -> None:
    g = np.asarray(gaps, dtype=float)
    n = len(g)
    assert n >= 100, f"{what}: only {n} headways measured"
    width = hi - lo
    summary = (f"{what}: n={n} min={g.min():.4f} max={g.max():.4f} mean={g.mean():.4f} "
               f"(expected U[{lo}, {hi}], mean {(lo + hi) / 2:.2f})")
    assert g.min() >= lo - TOL and g.max() <= hi + TOL, summary
    se = width / np.sqrt(12 * n)
    assert abs(g.mean() - (lo + hi) / 2) < 4 * se, summary
    # the whole range is used (a uniform sample of n >= 100 reaches within 10 % of both ends)
    assert g.min() < lo + 0.1 * width and g.max() > hi - 0.1 * width, summary
    ks = ks_uniform((g - lo) / width)
    assert ks < ks_limit(n), f"{summary}; KS vs uniform {ks:.3f} >= {ks_limit(n):.3f}"
    # not quantised to the 0.2 s tick: a uniform sample has ~1 % within 1e-3 s of a multiple of 0.2 s
    on_grid = np.abs(g - 0.2 * np.round(g / 0.2)) < 1e-3
    assert on_grid.mean() < 0.05, f"{summary}; {on_grid.mean():.1%} of the headways are multiples of 0.2 s"
    assert len(np.unique(np.round(g, 6))) > 0.95 * n, f"{summary}; headways take few distinct values"


@pytest.mark.parametrize("name", MODELS)
def test_initial_headways_uniform(sim, ls, name, seeds=SEEDS):
    """At reset, consecutive highway cars are headway*speed apart (front to front) and all drive at the model speed."""
    model = sim.models[name]
    gaps = []
    for seed in seeds:
        snap = sim.reset(name, seed)
        ids = highway_ids(ls)
        assert len(ids) > 20
        xs = np.sort([ls.vehicle.getPosition(v)[0] for v in ids])
        speeds = np.array([ls.vehicle.getSpeed(v) for v in ids])
        np.testing.assert_allclose(speeds, model.speed, atol=1e-9, err_msg=f"{name} seed {seed}: start speeds")
        gaps.extend(np.diff(xs) / model.speed)
        # the snapshot shows exactly the cars within sensor range, at the positions SUMO has
        ex, ey = ls.vehicle.getPosition(EGO)
        in_range = {v for v in ids if np.hypot(ls.vehicle.getPosition(v)[0] - ex,
                                               ls.vehicle.getPosition(v)[1] - ey) <= snap.sensor_range}
        assert {c.id for c in snap.others} == in_range
        for c in snap.others:
            assert c.x == ls.vehicle.getPosition(c.id)[0] and c.speed == model.speed
        # the pre-placed platoon spans the highway (cars beyond the merge too)
        assert xs[0] < sim.geometry.hw_in_x0 + model.headway_max * model.speed + 5.0
        assert xs[-1] > sim.geometry.hw_out_x1 - model.headway_max * model.speed - 10.0
    _check_uniform_headways(gaps, model.headway_min, model.headway_max, f"{name} initial")


@pytest.mark.parametrize("name", MODELS)
def test_detector_headways_uniform(sim, ls, name, seeds=SEEDS, detect_time=DETECT_TIME):
    """Time gaps between successive fronts crossing x = -300 (crossing times interpolated between ticks) while the
    ego brakes to a stop on the ramp: pre-placed cars and the entering stream alike, and nobody brakes."""
    model = sim.models[name]
    gaps = []
    for seed in seeds:
        sim.reset(name, seed)
        t_prev = 0.0
        x_prev = {v: ls.vehicle.getPosition(v)[0] for v in highway_ids(ls)}
        at_reset = set(x_prev)
        crossings: dict[str, float] = {}
        while True:
            res = sim.step(-5.0)
            t = res.snapshot.time
            assert res.outcome == Outcome.RUNNING or (res.outcome == Outcome.TIMED_OUT
                                                      and t >= sim.params.time_limit - 1e-9), res.outcome
            x_now = {}
            for v in highway_ids(ls):
                x = ls.vehicle.getPosition(v)[0]
                x_now[v] = x
                if v not in x_prev:
                    continue
                if x_prev[v] < DETECTOR_X <= x and v not in crossings:
                    crossings[v] = t_prev + (DETECTOR_X - x_prev[v]) / (x - x_prev[v]) * (t - t_prev)
                    speed = ls.vehicle.getSpeed(v)
                    assert abs(speed - model.speed) < 1e-6, \
                        f"{name} seed {seed}: {v} crossed x={DETECTOR_X} at {speed:.3f} m/s (model {model.speed})"
            x_prev, t_prev = x_now, t
            if t >= detect_time - 1e-9:
                break
        assert res.snapshot.ego.speed == 0.0 and res.snapshot.ego.x < -30.0  # the ego stopped well before the merge
        times = np.sort(list(crossings.values()))
        assert len(times) >= detect_time / model.headway_max - 2
        gaps.extend(np.diff(times))
        assert set(crossings) - at_reset, f"{name} seed {seed}: no car of the entering stream crossed the detector"
    _check_uniform_headways(gaps, model.headway_min, model.headway_max, f"{name} at x={DETECTOR_X}")


def test_start_speed_uniform(sim, n=200):
    """The ego's start speed ~ U(5, 25) m/s over 200 seeds; the ego starts at s = 0 with zero acceleration."""
    e = sim.params.ego
    assert (e.start_speed_min, e.start_speed_max) == (5.0, 25.0)
    speeds = []
    for seed in range(n):
        snap = sim.reset("heavy", 1000 + seed)
        assert snap.ego.speed == pytest.approx(sim.metrics.initial_speed, abs=1e-9)
        assert snap.ego.s == 0.0 and snap.ego.accel == 0.0 and snap.tick == 0
        speeds.append(snap.ego.speed)
    v = np.array(speeds)
    lo, hi = e.start_speed_min, e.start_speed_max
    msg = f"start speeds: min {v.min():.3f} max {v.max():.3f} mean {v.mean():.3f}"
    assert v.min() >= lo and v.max() <= hi, msg
    assert v.min() < lo + 1.0 and v.max() > hi - 1.0, msg
    assert abs(v.mean() - (lo + hi) / 2) < 4 * (hi - lo) / np.sqrt(12 * len(v)), msg
    ks = ks_uniform((v - lo) / (hi - lo))
    assert ks < ks_limit(len(v)), f"{msg}; KS {ks:.3f}"
    assert len(np.unique(np.round(v, 6))) == len(v)


# ----------------------------------------------------------------------------- longer statistical checks
@pytest.mark.slow
@pytest.mark.parametrize("name", MODELS)
def test_headways_uniform_many_seeds(sim, ls, name):
    """The same checks on 40 seeds and whole 100 s episodes (thousands of headways per model)."""
    test_initial_headways_uniform(sim, ls, name, seeds=range(100, 140))
    test_detector_headways_uniform(sim, ls, name, seeds=range(100, 140), detect_time=100.0)


@pytest.mark.slow
def test_start_speed_uniform_many_seeds(sim):
    test_start_speed_uniform(sim, n=3000)
