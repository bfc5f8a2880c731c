"""The second planner: its profiles obey the contract a supervisor relies on, as plain Python (no graph)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gap_planner.planner import GapPlanner, GapPlannerConfig
from merge_world.config import ConfigError, from_dict
from sumo_bridge.simulation import MergeSimulation


@pytest.fixture(scope="module")
def snapshots():
    sim = MergeSimulation()
    snaps = []
    for traffic, seed in (("heavy", 1), ("fast", 2)):
        snap = sim.reset(traffic, seed)
        for _ in range(40):            # hold the start speed: in view of the highway, short of a crash
            snaps.append(snap)
            res = sim.step(0.0)
            if res.done:
                break
            snap = res.snapshot
    sim.close()
    return snaps


def test_profile_on_the_tick_grid_with_the_first_jerk_as_command(snapshots):
    planner = GapPlanner(GapPlannerConfig(horizon_ticks=10))
    for snap in snapshots[::7]:
        p = planner.plan(snap)
        assert len(p.t) == len(p.s) == len(p.v) == len(p.a) == len(p.j) == 11
        np.testing.assert_allclose(np.diff(p.t), snap.dt)
        assert p.s[0] == pytest.approx(snap.ego.s) and p.v[0] == pytest.approx(snap.ego.speed)
        assert p.j[1] == pytest.approx(float(np.clip(p.jerk_command, -5, 5)))
        assert np.all(np.abs(p.j) <= 5 + 1e-9) and np.all(p.v >= -1e-9) and np.all(np.diff(p.s) >= -1e-9)


def test_infeasible_when_the_rollout_comes_closer_than_d_min(snapshots):
    snap = snapshots[-1]
    assert GapPlanner(GapPlannerConfig(d_min=0.0)).plan(snap).feasible
    far = GapPlanner(GapPlannerConfig(d_min=1e6)).plan(snap)
    assert not far.feasible and "d_min" in far.reason


def test_unknown_config_key_is_named():
    with pytest.raises(ConfigError, match="horizon"):
        from_dict(GapPlannerConfig, {"horizon": 3}, "gap_planner")


@pytest.mark.parametrize("field, value", [("desired_speed", 1e-100), ("time_gap", 1e300), ("accel", 1e-300),
                                          ("response", 1e-300)])
def test_controller_parameters_beyond_their_physical_bounds_are_refused_naming_them(field, value):
    """Positive values that overflow the IDM terms ((v / v0)^4, v * T, 1 / sqrt(a b)) are refused when the
    parameters are read (the gap_seeking node then sent no command on any tick; gap_planner's warm-up died with an
    OverflowError); GapPlannerConfig's share of them goes through the same rule."""
    from gap_planner.gap_seeking import GapSeekingParams
    with pytest.raises(ConfigError, match=rf"{field} must be in \["):
        GapSeekingParams(**{field: value})
    if field in ("desired_speed", "time_gap"):
        with pytest.raises(ConfigError, match=rf"{field} must be in \["):
            GapPlannerConfig(**{field: value})


def test_the_gap_seeking_node_sends_no_command_where_the_controller_overflows(monkeypatch):
    """A controller result that is no finite number (an overflow inside it, or inf) is no command: the node sends
    none rather than raising out of its callback or sending inf; otherwise it sends the in-process controller's jerk."""
    import gap_planner.gap_seeking_node as node_module
    from gap_planner.gap_seeking import GapSeekingParams, gap_seeking_jerk
    from merge_world.ros_io import msg_to_snapshot, snapshot_to_msg
    from merge_world.scenes import make_snapshot
    world = snapshot_to_msg(make_snapshot(ego_s=100.0, ego_v=12.0, cars=[(170.0, 7.0)]))
    assert node_module.command(world, GapSeekingParams()) == \
        gap_seeking_jerk(msg_to_snapshot(world), GapSeekingParams())

    def overflows(snap, p):
        raise OverflowError("(34, 'Numerical result out of range')")
    for broken in (overflows, lambda snap, p: math.inf):
        monkeypatch.setattr(node_module, "gap_seeking_jerk", broken)
        assert node_module.command(world, GapSeekingParams()) is None
