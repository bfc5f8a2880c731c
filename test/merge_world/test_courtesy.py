"""The follower's reaction model (merge_world.courtesy): a Krauss driver's braking behind the ego, who its follower
is, and a remembered table that reads the reaction at the harder corner of its grid."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from merge_world.courtesy import (ACCEL_STEP, GAP_STEP, SPEED_STEP, FollowerModel, FollowerReaction, follower_of,
                                  reaction_decel)
from merge_world.scenes import make_snapshot

MODEL = FollowerModel()
REACTION = FollowerReaction(MODEL)
P = REACTION.params


def decel(gap, v_f, v_e, a_e=0.0):
    return reaction_decel(gap, v_f, v_e, a_e, *P[:5], int(P[5]), P[6])


def test_a_slower_ego_close_ahead_forces_the_limit_and_a_matched_one_at_a_safe_gap_forces_nothing():
    assert decel(2.0, 7.0, 0.5) > MODEL.decel            # creeping into the junction in front of a 7 m/s car
    assert decel(5.0, 7.0, 7.0) == 0.0                   # at its speed, beyond its safe gap (0.5 + 0.4 * 7 m)
    assert decel(40.0, 7.0, 7.5, 1.0) == 0.0             # faster and pulling away
    # the ego accelerating away needs less of the follower than one that holds its speed
    assert decel(8.0, 7.0, 1.0, 4.0) < decel(8.0, 7.0, 1.0, 0.0)


@settings(max_examples=60, deadline=None)
@given(g=st.floats(0.0, 59.0), vf=st.floats(0.0, 29.0), ve=st.floats(0.0, 29.0), a=st.floats(0.0, 4.4))
def test_the_reaction_is_harder_for_a_shorter_gap_a_faster_follower_and_a_slower_ego(g, vf, ve, a):
    d = decel(g, vf, ve, a)
    assert d >= 0.0 and math.isfinite(d)
    slack = 0.05 * d + 0.05   # up to the reaction's time step (a few per cent)
    assert decel(g + 1.0, vf, ve, a) <= d + slack
    assert decel(g, vf + 0.5, ve, a) >= d - slack
    assert decel(g, vf, ve + 0.5, a) <= d + slack


@settings(max_examples=60, deadline=None)
@given(g=st.floats(0.0, 59.0), vf=st.floats(0.0, 29.0), ve=st.floats(0.0, 29.0), a=st.floats(0.0, 4.4))
def test_the_table_reads_the_reaction_at_the_harder_grid_corner(g, vf, ve, a):
    s = make_snapshot(ego_s=150.0 + 5.0, ego_v=ve, ego_a=a, cars=[(150.0 - g, vf)], merge_s=150.0, conflict_s=140.0)
    got = REACTION.of_snapshot(s)
    corner = decel(math.floor(g / GAP_STEP + 1e-9) * GAP_STEP, math.ceil(vf / SPEED_STEP - 1e-9) * SPEED_STEP,
                   math.floor(ve / SPEED_STEP + 1e-9) * SPEED_STEP, math.floor(a / ACCEL_STEP + 1e-9) * ACCEL_STEP)
    assert got == pytest.approx(corner, rel=1e-6, abs=1e-5)
    exact = decel(g, vf, ve, a)
    assert got >= exact - 0.05 * exact - 0.05   # not below the exact reaction (monotone up to its time step)


def test_the_follower_is_the_nearest_car_behind_the_ego_once_it_is_in_the_conflict_area():
    cars_s, cars_v, lengths = np.array([120.0, 131.0, 160.0]), np.array([7.0, 6.0, 8.0]), np.full(3, 5.0)
    assert follower_of(139.9, 5.0, 140.0, cars_s, cars_v, lengths, 100.0)[0] == math.inf   # on the ramp
    gap, v, m = follower_of(142.0, 5.0, 140.0, cars_s, cars_v, lengths, 100.0)
    assert m == 1
    assert (gap, v) == (pytest.approx(6.0), 6.0)   # to the ego's rear, projected onto the highway
    gap, v, _ = follower_of(150.0, 5.0, 140.0, cars_s, cars_v, lengths, 100.0)
    assert (gap, v) == (pytest.approx(14.0), 6.0)
    gap, _, _ = follower_of(134.0, 5.0, 130.0, cars_s, cars_v, lengths, 100.0)
    assert gap == pytest.approx(-2.0)              # a car beside the ego, on the highway next to the junction ...
    beside = make_snapshot(ego_s=134.0, ego_v=12.0, cars=[(131.0, 7.0)], merge_s=140.0, conflict_s=130.0)
    assert REACTION.of_snapshot(beside) == math.inf   # ... is a collision, even when the ego is faster
    assert follower_of(150.0, 5.0, 140.0, cars_s, cars_v, lengths, 10.0)[0] == math.inf   # out of range


def test_a_world_state_without_a_conflict_area_uses_the_merge_point():
    s = make_snapshot(ego_s=145.0, ego_v=1.0, cars=[(138.0, 7.0)], merge_s=150.0)
    assert s.conflict_start == 150.0 and REACTION.of_snapshot(s) == 0.0
    s = make_snapshot(ego_s=145.0, ego_v=1.0, cars=[(138.0, 7.0)], merge_s=150.0, conflict_s=140.0)
    assert s.conflict_start == 140.0 and REACTION.of_snapshot(s) > MODEL.decel


def test_a_bad_follower_model_is_refused_with_its_field():
    from merge_world.config import ConfigError
    with pytest.raises((ValueError, ConfigError), match="decel"):
        FollowerModel(decel=0.0)


def test_a_lookup_returns_the_same_on_first_use_as_after():
    """The table stores float32: the first lookup of a cell returns the stored value too, so what the planner and
    the checks read does not depend on what the process looked up before (the golden trace ran in any order)."""
    from merge_world.courtesy import lookup
    fresh, used = FollowerReaction(FollowerModel()), FollowerReaction(FollowerModel())
    cases = [(3.7, 6.9, 2.1, 0.4), (0.6, 12.0, 1.0, 0.0), (11.2, 8.3, 5.5, 1.7)]

    def read(r, c):
        return float(lookup(r.table, *c, r.params))
    first = [read(used, c) for c in cases]
    assert [read(used, c) for c in cases] == first == [read(fresh, c) for c in reversed(cases)][::-1]
    assert all(float(np.float32(x)) == x for x in first) and max(first) > 0
