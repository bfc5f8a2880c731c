"""The second planner: its profiles obey the contract a supervisor relies on, as plain Python (no graph)."""
from __future__ import annotations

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


def test_the_gap_seeking_node_sends_no_command_where_the_controller_overflows():
    """The guard bounds a world state's speeds, not the controller's parameters: with a desired speed that passes
    its check (> 0) but makes the IDM's free-road term (v / v0)^4 overflow, the node sends no command rather than
    raising out of its callback; with ordinary ones it sends the in-process controller's jerk."""
    from gap_planner.gap_seeking import GapSeekingParams, gap_seeking_jerk
    from gap_planner.gap_seeking_node import command
    from merge_world.ros_io import msg_to_snapshot, snapshot_to_msg
    from merge_world.scenes import make_snapshot
    world = snapshot_to_msg(make_snapshot(ego_s=100.0, ego_v=12.0, cars=[(170.0, 7.0)]))
    assert command(world, GapSeekingParams(desired_speed=1e-100)) is None
    assert command(world, GapSeekingParams()) == gap_seeking_jerk(msg_to_snapshot(world), GapSeekingParams())
