"""Bad world states at every consumer of the graph at once: the ST planner, the policy, the supervisor and the
recorder are sent NaN, inf, a negative speed, duplicate ids, a repeated and a backwards tick, and a scene with
hundreds of vehicles. Each node names the problem in its log, answers only what it can plan on, keeps running,
and the recorder keeps every message it was sent."""
from __future__ import annotations

import dataclasses
import math
import time

import pytest
from merge_interfaces.msg import JerkCommand, SpeedProfile, VehicleState, WorldState
from rclpy.qos import QoSProfile, ReliabilityPolicy

from graph_helpers import ROOT, spin_until, start_node, stop, publish_route
from merge_recorder.mcap_io import iter_decoded, load_recording
from merge_world.ros_io import snapshot_to_msg
from sumo_bridge.simulation import MergeSimulation

pytestmark = pytest.mark.graph
QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
EPISODE = 7



def world_states() -> list[tuple[str, WorldState]]:
    """(label, message) in publication order; 'ok*' ones are plannable."""
    sim = MergeSimulation()
    snap = sim.reset("heavy", 4)
    while len(snap.others) < 2:   # until the ego sees highway cars
        snap = sim.step(0.0).snapshot
    sim.close()

    def msg(tick: int, **ego) -> WorldState:
        s = dataclasses.replace(snap, tick=tick, time=tick * snap.dt, episode_id=EPISODE,
                                ego=dataclasses.replace(snap.ego, **ego) if ego else snap.ego)
        return snapshot_to_msg(s, 100.0 + tick * snap.dt)

    nan = msg(1, speed=math.nan)
    negative = msg(2)
    negative.vehicles[0].speed = -3.0
    duplicate = msg(3)
    duplicate.vehicles.append(duplicate.vehicles[0])
    inf = msg(4, x=math.inf)
    crowd = msg(6)
    far = max(v.s for v in crowd.vehicles) + 200.0
    crowd.vehicles.extend(VehicleState(id=f"crowd{i}", x=500.0 + 8.0 * i, y=0.0, s=far + 8.0 * i, speed=20.0,
                                       length=5.0, on_ego_path=True) for i in range(300))
    return [("ok0", msg(0)), ("nan", nan), ("negative", negative), ("duplicate", duplicate), ("inf", inf),
            ("ok5", msg(5)), ("repeated", msg(5)), ("backwards", msg(2)), ("crowd", crowd)]


def test_every_node_names_bad_states_and_keeps_running(ros, tmp_path):
    rec_path = tmp_path / "bad.mcap"
    sent = world_states()
    procs = {
        "st": start_node("st_planner", "st_planner_node", params_file="package://st_planner/config/st_planner.param.yaml",
                         log_name="bad_st"),
        "rl": start_node("ddpg_policy", "ddpg_policy_node", {"model_dir": str(ROOT / "models" / "heavy")},
                         params_file="package://ddpg_policy/config/ddpg_policy.param.yaml", log_name="bad_rl"),
        "supervisor": start_node("merge_supervisor", "merge_supervisor_node",
                                 params_file="package://merge_supervisor/config/merge_supervisor.param.yaml", log_name="bad_sup"),
        "recorder": start_node("merge_recorder", "recorder_node", {"output": str(rec_path)}, log_name="bad_rec"),
    }
    got = {"st": [], "rl": [], "cmd": []}
    ros.create_subscription(SpeedProfile, "/merge/st_plan", lambda m: got["st"].append(m.tick), QOS)
    ros.create_subscription(SpeedProfile, "/merge/rl_plan", lambda m: got["rl"].append(m.tick), QOS)
    ros.create_subscription(JerkCommand, "/merge/jerk_command", lambda m: got["cmd"].append(m.tick), QOS)
    pub = ros.create_publisher(WorldState, "/merge/world_state", QOS)
    route_pub = publish_route(ros)  # noqa: F841 (latched: kept while the nodes run)
    try:
        assert spin_until(ros, lambda: pub.get_subscription_count() >= 4, 60), "nodes did not subscribe"
        assert spin_until(ros, lambda: ros.count_publishers("/merge/rl_plan") > 0, 30)
        time.sleep(1.0)
        for label, m in sent:
            pub.publish(m)
            if label.startswith("ok"):
                assert spin_until(ros, lambda: m.tick in got["cmd"], 20), f"no command for {label}"
            spin_until(ros, lambda: False, 1.2)     # the nodes throttle their error logs to one a second
        for name, p in procs.items():
            assert p.poll() is None, f"{name} died on bad input (log/test/bad_*.log)"
    finally:
        codes = {name: stop(p, timeout=15) for name, p in procs.items()}
    assert codes["recorder"] == 0

    # answered exactly the plannable states: every node's input guard drops the broken ones, the repeated and the
    # backwards tick, and the crowd (300 more cars than a sensor reports, far outside its range)
    assert got["st"] == got["rl"] == got["cmd"] == [0, 5]
    for name in ("bad_st", "bad_rl", "bad_sup"):
        log = (ROOT / "log" / "test" / f"{name}.log").read_text()
        for tick, what in ((1, "non_finite: vehicle 'ego'"), (2, "out_of_range: vehicle"),
                           (3, "malformed: duplicate vehicle id"), (4, "non_finite: vehicle 'ego'"),
                           (5, "repeated: episode 7 tick 5"), (2, "backwards: episode 7 tick 2"),
                           (6, "too_many_vehicles: ")):
            assert f"tick {tick}: {what}" in log, f"{name}: no log line with {what!r}"
    # nothing recorded is lost: every world state sent, bad ones included, is in the file as sent
    recorded = [m for _, m in iter_decoded(load_recording(rec_path), ["/merge/world_state"])]
    assert [(m.tick, len(m.vehicles)) for m in recorded] == [(m.tick, len(m.vehicles)) for _, m in sent]
    assert math.isnan(recorded[1].ego.speed) and recorded[2].vehicles[0].speed == -3.0
