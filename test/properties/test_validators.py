"""Property-based tests (hypothesis) for the message validators and the planner's inputs."""
from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from st_planner.planner import STPlanner
from merge_world.scenes import MERGE_S, make_snapshot
from merge_world.ros_io import msg_to_snapshot, snapshot_to_msg
from merge_world.world import VehicleState, WorldSnapshot, validate_snapshot

any_float = st.floats(allow_nan=True, allow_infinity=True, width=64)
FIELDS = ("x", "y", "s", "speed", "accel", "length")


def vehicle(i, values):
    return VehicleState(f"car{i}", *values)


@st.composite
def snapshots(draw, finite=False):
    num = st.floats(-1e4, 1e4) if finite else any_float
    n = draw(st.integers(0, 6))
    others = tuple(vehicle(i, [draw(num) for _ in FIELDS]) for i in range(n))
    ego = VehicleState("ego", *[draw(num) for _ in FIELDS])
    return WorldSnapshot(time=0.0, tick=0, episode_id=0, merge_s=MERGE_S, goal_s=MERGE_S + 50, ego=ego,
                         others=others)


def is_valid(snap) -> bool:
    return all(math.isfinite(getattr(v, f)) for v in (snap.ego,) + snap.others for f in FIELDS) and all(
        v.speed >= 0 and v.length > 0 for v in (snap.ego,) + snap.others)


@settings(max_examples=300, deadline=None)
@given(snapshots())
def test_validator_accepts_exactly_the_valid_snapshots(snap):
    try:
        validate_snapshot(snap)
        accepted = True
    except ValueError as exc:
        accepted = False
        msg = str(exc)
        assert "ego" in msg or "car" in msg  # names the vehicle
        assert any(f"'{f}'" in msg for f in FIELDS)  # and the field
    assert accepted == is_valid(snap)


@settings(max_examples=200, deadline=None)
@given(snapshots())
def test_message_round_trip_validates_the_same_way(snap):
    msg = snapshot_to_msg(snap)
    try:
        back = msg_to_snapshot(msg)
    except ValueError:
        assert not is_valid(snap)
        return
    assert is_valid(snap)
    assert back.ego == snap.ego
    assert sorted(back.others, key=lambda v: v.id) == sorted(snap.others, key=lambda v: v.id)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(ego_s=st.floats(0, 200), ego_v=st.floats(0, 30), ego_a=st.floats(-6, 4.5),
       cars=st.lists(st.tuples(st.floats(100, 300), st.floats(0, 30)), max_size=8))
def test_planner_on_any_valid_scene_meets_the_limits(ego_s, ego_v, ego_a, cars):
    planner = _planner()
    plan = planner.plan(make_snapshot(ego_s=ego_s, ego_v=ego_v, ego_a=ego_a, cars=cars))
    assert np.all(np.isfinite(plan.s)) and np.all(np.isfinite(plan.j))
    if plan.feasible:
        assert plan.v.min() >= -1e-6 and plan.v.max() <= 30 + 1e-6
        assert plan.a[1:].min() >= -6 - 1e-6 and plan.a[1:].max() <= 4.5 + 1e-6
        assert np.abs(plan.j[1:]).max() <= 5 + 1e-6
        assert plan.min_gap >= 0.0
    else:
        assert plan.source == "braking" and plan.reason


_PLANNER = []


def _planner():
    if not _PLANNER:
        _PLANNER.append(STPlanner())
    return _PLANNER[0]
