"""The st_planner node answers over DDS from another process; bad world states are logged, not fatal."""
from __future__ import annotations

import math

import numpy as np
import pytest
from merge_interfaces.msg import SpeedProfile, WorldState
from merge_interfaces.srv import PlanFromState
from rclpy.qos import QoSProfile, ReliabilityPolicy

from graph_helpers import call_service, spin_until, start_node, stop
from st_planner.planner import STPlanner
from merge_world.scenes import make_snapshot
from merge_world.ros_io import snapshot_to_msg

pytestmark = pytest.mark.graph
QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)



def test_plans_for_the_same_tick_over_dds(ros):
    proc = start_node("st_planner", "st_planner_node", params_file="package://st_planner/config/st_planner.param.yaml", log_name="st_node")
    plans: list[SpeedProfile] = []
    pub = ros.create_publisher(WorldState, "/merge/world_state", QOS)
    ros.create_subscription(SpeedProfile, "/merge/st_plan", plans.append, QOS)
    client = ros.create_client(PlanFromState, "/merge/st_plan_from_state")
    try:
        snap = make_snapshot(ego_s=100.0, ego_v=12.0, cars=[(150.0, 7.0), (139.0, 7.0), (128.0, 7.0)])
        assert spin_until(ros, lambda: ros.count_subscribers("/merge/world_state") > 0, 20)
        msg = snapshot_to_msg(snap)
        msg.episode_id, msg.tick = 4, 7
        pub.publish(msg)
        assert spin_until(ros, lambda: plans, 20), "no plan received"
        p = plans[-1]
        assert (p.episode_id, p.tick, p.planner) == (4, 7, "st") and p.feasible
        # the node's plan is the in-process planner's plan for the same state
        local = STPlanner().plan(snap)
        assert p.jerk_command == pytest.approx(local.jerk_command, abs=1e-9)
        np.testing.assert_allclose(p.s, local.s, atol=1e-9)
        # NaN in the state: no plan, the node survives and plans the next valid state
        bad = snapshot_to_msg(snap)
        bad.episode_id, bad.tick = 4, 8
        bad.vehicles[0].speed = math.nan
        pub.publish(bad)
        ok = snapshot_to_msg(snap)
        ok.episode_id, ok.tick = 4, 9
        pub.publish(ok)
        assert spin_until(ros, lambda: plans[-1].tick == 9, 20)
        assert [q.tick for q in plans] == [7, 9]
        # repeated tick is ignored
        pub.publish(ok)
        spin_until(ros, lambda: False, 0.5)
        assert [q.tick for q in plans] == [7, 9]
        # the service plans from a given (e.g. predicted) state
        req = PlanFromState.Request(state=snapshot_to_msg(snap))
        resp = call_service(ros, client, req)
        assert resp.plan.feasible and resp.plan.jerk_command == pytest.approx(local.jerk_command, abs=1e-9)
        req.state.ego.length = -1.0
        resp = call_service(ros, client, req)
        assert not resp.plan.feasible and resp.plan.reason.startswith("out_of_range: vehicle 'ego'")   # the guard's
        assert (resp.plan.episode_id, resp.plan.tick) == (req.state.episode_id, req.state.tick) and not resp.plan.t
        assert proc.poll() is None
    finally:
        assert stop(proc) == 0


def test_parameters_are_declared_read_only_with_descriptions_and_the_given_values(ros):
    """What `ros2 param describe / get` show: every parameter declared with its type, a description and read_only,
    holding the value the node runs with (here an override of the installed file's)."""
    from rcl_interfaces.msg import ParameterType
    from rcl_interfaces.srv import DescribeParameters, GetParameters
    proc = start_node("ddpg_policy", "ddpg_policy_node", {"rollout_ticks": 7},
                      params_file="package://ddpg_policy/config/ddpg_policy.param.yaml", log_name="params_rl")
    try:
        names = ["rollout_ticks", "model_dir", "world_topic", "route_topic", "vehicle_model_file"]
        desc = call_service(ros, ros.create_client(DescribeParameters, "/ddpg_policy/describe_parameters"),
                            DescribeParameters.Request(names=names), timeout=30).descriptors
        assert [d.name for d in desc] == names
        assert all(d.read_only and d.description for d in desc)
        assert desc[0].type == ParameterType.PARAMETER_INTEGER and desc[0].integer_range[0].from_value == 1
        assert {d.type for d in desc[1:]} == {ParameterType.PARAMETER_STRING}
        values = call_service(ros, ros.create_client(GetParameters, "/ddpg_policy/get_parameters"),
                              GetParameters.Request(names=["rollout_ticks", "model_dir"])).values
        assert values[0].integer_value == 7 and values[1].string_value == "package://ddpg_policy/models/heavy"
    finally:
        assert stop(proc) == 0


@pytest.mark.parametrize("override, named", [
    ("rollout_tick:=3", "unknown parameter(s) rollout_tick"),
    pytest.param("rollout_ticks:=0", "rollout_ticks", marks=pytest.mark.slow),
    pytest.param("model_dir:=package://no_such_package/models/x", "no_such_package", marks=pytest.mark.slow)])
def test_a_bad_or_unknown_parameter_stops_start_up_naming_it(override, named):
    import subprocess

    from graph_helpers import node_exe
    proc = subprocess.run([node_exe("ddpg_policy", "ddpg_policy_node"), "--ros-args", "-p", override],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and named in proc.stderr, proc.stderr[-2000:]
