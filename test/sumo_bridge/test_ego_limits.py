"""The ego's jerk, acceleration and speed limits: kinematics.ego_step in isolation, then end to end through SUMO.

Paper: speed 0..30 m/s, acceleration -6..4.5 m/s^2, jerk -5..5 m/s^3. ego_step clips jerk, then acceleration, then
speed, and recomputes the realised acceleration and jerk from the clipped speed; the position advances with the
new speed (SUMO's Euler update, s1 = s + v1*dt).
"""
from __future__ import annotations

import numpy as np
import pytest

from merge_world.kinematics import EgoLimits, ego_step
from sumo_bridge.simulation import EGO, Outcome

DT = 0.2
LIM = EgoLimits()
approx = pytest.approx


def test_default_limits_are_the_papers(sim):
    assert (LIM.speed_max, LIM.accel_min, LIM.accel_max, LIM.jerk_min, LIM.jerk_max) == (30.0, -6.0, 4.5, -5.0, 5.0)
    assert sim.limits == LIM  # the shipped vehicle model gives the same limits


@pytest.mark.parametrize("jerk, expected", [(50.0, 5.0), (5.0, 5.0), (2.5, 2.5), (-2.5, -2.5), (-5.0, -5.0),
                                            (-1e6, -5.0)])
def test_jerk_clipped(jerk, expected):
    s1, v1, a1, j = ego_step(10.0, 10.0, 0.0, jerk, DT, LIM)
    assert j == approx(expected)
    assert a1 == approx(expected * DT)
    assert v1 == approx(10.0 + expected * DT * DT)
    assert s1 == approx(10.0 + v1 * DT)


def test_accel_saturates_at_max():
    _, v1, a1, j = ego_step(0.0, 10.0, 4.4, 5.0, DT, LIM)   # 4.4 + 1.0 would be 5.4
    assert a1 == approx(4.5) and j == approx(0.5) and v1 == approx(10.0 + 4.5 * DT)
    _, _, a1, j = ego_step(0.0, 10.0, 4.5, 100.0, DT, LIM)
    assert a1 == approx(4.5) and j == approx(0.0)


def test_accel_saturates_at_min():
    _, v1, a1, j = ego_step(0.0, 20.0, -5.9, -5.0, DT, LIM)
    assert a1 == approx(-6.0) and j == approx(-0.5) and v1 == approx(20.0 - 6.0 * DT)
    _, _, a1, j = ego_step(0.0, 20.0, -6.0, -100.0, DT, LIM)
    assert a1 == approx(-6.0) and j == approx(0.0)


def test_speed_clipped_at_zero_recomputes_accel_and_jerk():
    s1, v1, a1, j = ego_step(7.0, 0.5, -6.0, -5.0, DT, LIM)  # would reach 0.5 - 1.2 < 0
    assert v1 == 0.0 and s1 == 7.0
    assert a1 == approx(-0.5 / DT)              # realised: 0.5 m/s lost in one tick
    assert j == approx((-2.5 + 6.0) / DT)       # the stop itself is a jerk (17.5 m/s^3)
    s1, v1, a1, j = ego_step(7.0, 0.0, 0.0, -5.0, DT, LIM)   # standing still: no reversing
    assert (s1, v1, a1, j) == (7.0, 0.0, 0.0, 0.0)


def test_speed_clipped_at_max_recomputes_accel_and_jerk():
    s1, v1, a1, j = ego_step(0.0, 29.5, 4.5, 5.0, DT, LIM)
    assert v1 == 30.0 and s1 == approx(30.0 * DT)
    assert a1 == approx(0.5 / DT) and j == approx((2.5 - 4.5) / DT)
    s1, v1, a1, j = ego_step(0.0, 30.0, 0.0, 5.0, DT, LIM)
    assert (v1, a1, j) == (30.0, 0.0, 0.0) and s1 == approx(30.0 * DT)


def test_custom_limits_are_used():
    lim = EgoLimits(speed_max=20.0, accel_min=-3.0, accel_max=2.0, jerk_min=-1.0, jerk_max=1.0)
    _, _, a1, j = ego_step(0.0, 10.0, 0.0, 10.0, DT, lim)
    assert j == approx(1.0) and a1 == approx(0.2)
    _, _, a1, _ = ego_step(0.0, 10.0, 1.9, 10.0, DT, lim)
    assert a1 == approx(2.0)
    _, v1, _, _ = ego_step(0.0, 19.9, 2.0, 1.0, DT, lim)
    assert v1 == 20.0


def test_random_states_respect_every_limit():
    rng = np.random.default_rng(0)
    for _ in range(5000):
        s, v = rng.uniform(-10, 300), rng.uniform(0, 30)
        a, jerk = rng.uniform(-6, 4.5), rng.uniform(-100, 100)
        if rng.random() < 0.2:
            v = float(rng.choice([0.0, 30.0]))
        s1, v1, a1, j = ego_step(s, v, a, jerk, DT, LIM)
        assert 0.0 <= v1 <= 30.0
        assert -6.0 - 1e-9 <= a1 <= 4.5 + 1e-9
        assert s1 == approx(s + v1 * DT, abs=1e-9)
        assert a1 == approx((v1 - v) / DT, abs=1e-9) and j == approx((a1 - a) / DT, abs=1e-6)
        a_wanted = min(max(a + min(max(jerk, -5.0), 5.0) * DT, -6.0), 4.5)
        if 0.0 < v + a_wanted * DT < 30.0:  # speed not clipped: the jerk limit holds
            assert -5.0 - 1e-6 <= j <= 5.0 + 1e-6


# ----------------------------------------------------------------------------- end to end through SUMO
def _seed_with_start_speed(sim, pred) -> int:
    for seed in range(100):
        sim.reset("low", seed)
        if pred(sim.metrics.initial_speed):
            return seed
    raise AssertionError("no seed with the wanted start speed")


def _drive_and_check(sim, ls, seed: int, jerk_cmd: float, max_ticks: int = 500):
    """Command ``jerk_cmd`` every tick; check each SUMO snapshot against ego_step replayed here."""
    snap = sim.reset("low", seed)
    v, a = snap.ego.speed, 0.0
    states = []
    for _ in range(max_ticks):
        s1, v1, a1, j1 = ego_step(snap.ego.s, v, a, jerk_cmd, DT, LIM)
        res = sim.step(jerk_cmd)
        assert res.applied_jerk == approx(j1, abs=1e-9)
        if res.outcome == Outcome.CRASHED:
            break
        e = res.snapshot.ego
        assert e.speed == approx(v1, abs=1e-6), f"tick {res.snapshot.tick}: SUMO speed {e.speed} vs commanded {v1}"
        assert ls.vehicle.getSpeed(EGO) == approx(v1, abs=1e-6)
        assert e.s - snap.ego.s == approx(v1 * DT, abs=1e-6), f"tick {res.snapshot.tick}: position advance"
        assert e.accel == approx(a1, abs=1e-9)
        assert ls.vehicle.getAcceleration(EGO) == approx(a1, abs=1e-6)
        assert 0.0 <= e.speed <= 30.0 + 1e-9 and -6.0 - 1e-9 <= e.accel <= 4.5 + 1e-9
        states.append((e.speed, e.accel, res.applied_jerk))
        v, a, snap = v1, a1, res.snapshot
        if res.done:
            break
    return np.array(states)


def test_full_throttle_in_sumo_saturates_at_limits(sim, ls):
    seed = _seed_with_start_speed(sim, lambda v: v > 18.0)
    st = _drive_and_check(sim, ls, seed, +100.0)
    speed, accel, jerk = st.T
    assert len(st) >= 10
    assert np.sum(np.isclose(accel, 4.5)) >= 2, "never reached the acceleration limit"
    assert np.sum(np.isclose(speed, 30.0)) >= 3, "never reached the speed limit"
    assert speed.max() <= 30.0 + 1e-9 and accel.max() <= 4.5 + 1e-9
    unclipped = speed < 30.0 - 1e-9
    assert np.all(jerk[unclipped] <= 5.0 + 1e-9)


def test_full_braking_in_sumo_stops_without_reversing(sim, ls):
    seed = _seed_with_start_speed(sim, lambda v: v > 15.0)
    st = _drive_and_check(sim, ls, seed, -100.0, max_ticks=60)
    speed, accel, jerk = st.T
    assert np.sum(np.isclose(accel, -6.0)) >= 2, "never reached the deceleration limit"
    assert speed.min() == 0.0 and np.all(speed[np.argmax(speed == 0.0):] == 0.0)
    assert accel.min() >= -6.0 - 1e-9
    moving = speed > 0.0
    assert np.all(jerk[moving] >= -5.0 - 1e-9)
    assert sim.snapshot.ego.x < sim.geometry.hw_in_x1  # stopped on the ramp, before the junction
