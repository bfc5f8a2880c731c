"""What a node sends when its core fails or a planner overshoots, with the nodes built in this process and their
callbacks called directly (no graph): a planner that raises on a PlanFromState request answers an infeasible
plan and the node goes on; the supervisor commands within the vehicle model's jerk limits and refuses a brake
fallback that is no deceleration, and a QoS override it would not apply; a tick superseded before its plans is
counted; a local terminal planner that raises makes the rollout unsafe, and its bug is counted."""
from __future__ import annotations

from dataclasses import dataclass

import pytest

pytestmark = pytest.mark.graph   # rclpy in this process


@pytest.fixture
def ros():
    import rclpy
    rclpy.init(args=[])
    yield
    rclpy.try_shutdown()


@dataclass(frozen=True)
class NoConfig:
    """A planner without parameters of its own."""


class RaisesAfterWarmup:
    """A plugged-in planner with a bug: its first plan (the node's warm-up) works, every later one raises."""

    def __init__(self):
        self.calls = 0

    def plan(self, snapshot):
        self.calls += 1
        if self.calls > 1:
            raise RuntimeError("index out of range in my planner")


def test_a_planner_that_raises_on_a_service_request_answers_infeasible_and_the_node_goes_on(ros):
    from merge_interfaces.srv import PlanFromState
    from merge_world.planner_node import PlannerNode
    from merge_world.ros_io import snapshot_to_msg
    from merge_world.scenes import make_snapshot
    node = PlannerNode("raising_planner", "raising", NoConfig, lambda config, vehicle: RaisesAfterWarmup())
    try:
        request = PlanFromState.Request(state=snapshot_to_msg(make_snapshot(ego_s=100.0, cars=[(170.0, 7.0)],
                                                                            tick=7)))
        request.state.episode_id = 3
        for n in (1, 2):
            response = node.on_plan_request(request, PlanFromState.Response())
            assert not response.plan.feasible and response.plan.reason.startswith("internal_error: the planner raised")
            assert (response.plan.planner, response.plan.episode_id, response.plan.tick) == ("raising", 3, 7)
            assert len(response.plan.t) == 0 and node.drops.counts == {"internal_error": n}
        request.state.ego.speed = float("nan")   # a state the guard refuses: the answer names why
        response = node.on_plan_request(request, PlanFromState.Response())
        assert not response.plan.feasible and response.plan.reason.startswith("non_finite")
        assert (response.plan.episode_id, response.plan.tick) == (3, 7) and node.drops.counts["non_finite"] == 1
    finally:
        node.destroy_node()


def _supervisor(*overrides: str):
    from merge_supervisor.node import MergeSupervisor
    from merge_world.config import share_file
    import rclpy
    rclpy.shutdown()
    rclpy.init(args=["--ros-args", "--params-file",
                     str(share_file("merge_supervisor", "config/merge_supervisor.param.yaml")),
                     *[a for o in overrides for a in ("-p", o)]])
    return MergeSupervisor()


def test_the_supervisor_commands_within_the_vehicle_models_jerk_limits(ros):
    from merge_supervisor.node import TickInputs
    from merge_world.ros_io import snapshot_to_msg
    from merge_world.scenes import make_snapshot
    node = _supervisor()
    sent = []

    class Capture:
        def publish(self, msg):
            sent.append(msg)
    node.cmd_pub, node.decision_pub = Capture(), Capture()
    try:
        lim = node.vehicle.limits
        for tick, (jerk, expected) in enumerate([(5e6, lim.jerk_max), (-7.0, lim.jerk_min), (1.25, 1.25)]):
            world = snapshot_to_msg(make_snapshot(ego_s=100.0, tick=tick))
            node.publish(TickInputs(world=world, received=0.0), jerk, "rl", "rl_safe")
            command, decision = sent[-2:]
            assert command.jerk == decision.jerk == expected
    finally:
        node.destroy_node()


@pytest.mark.parametrize("value", ["0.0", "-2.0"])
def test_a_brake_fallback_that_is_no_deceleration_stops_start_up_naming_it(ros, value):
    from merge_world.config import ConfigError
    with pytest.raises(ConfigError, match=rf"fallback_decel must be > 0 \(a deceleration\), got {value}"):
        _supervisor(f"fallback_decel:={value}")


def test_a_tick_still_undecided_when_its_successor_comes_is_counted_as_superseded(ros):
    """A real-time source does not wait for the command: a tick whose plans have not come by the next world state
    gets none, and the supervisor says so (a drop reason) instead of passing over it in silence. (The shipped file's
    terminal_plan local needs no route.)"""
    from merge_world.ros_io import snapshot_to_msg
    from merge_world.scenes import make_snapshot
    from rclpy.serialization import serialize_message
    node = _supervisor()
    sent = []
    node.cmd_pub = node.decision_pub = type("Capture", (), {"publish": lambda self, msg: sent.append(msg)})()
    try:
        for tick in (0, 1):
            node.on_world(serialize_message(snapshot_to_msg(make_snapshot(ego_s=100.0 + tick, tick=tick))))
        assert node.drops.counts == {"superseded": 1} and not sent
    finally:
        node.destroy_node()


def test_a_qos_override_is_refused_naming_it_rather_than_ignored(ros):
    from merge_world.config import ConfigError
    with pytest.raises(ConfigError, match=r"QoS overrides are not taken \(qos_overrides\./merge/world_state\."
                                          r"subscription\.reliability\)"):
        _supervisor("qos_overrides./merge/world_state.subscription.reliability:=best_effort")


class RaisingTerminalPlanner:
    def __init__(self, exc):
        self.exc = exc

    def plan(self, snapshot):
        raise self.exc


@pytest.mark.parametrize("planner, counted", [
    (None, {}),                                                                   # the shipped local planner
    (RaisingTerminalPlanner(ValueError("state outside the lattice")), {"terminal_refused": 1}),   # refused: unsafe
    (RaisingTerminalPlanner(RuntimeError("index out of range")), {"internal_error": 1}),   # its bug: unsafe, counted
])
def test_a_local_terminal_planner_that_raises_makes_the_rollout_unsafe_and_a_bug_is_counted(ros, planner, counted):
    """Lines 8-11 with terminal_plan local: a safe RL rollout on an empty road has a feasible ST plan from x_n (the
    shipped planner); a planner that raises instead leaves the tick with terminal_ok False at once (the ST plan
    decides); the drop counts name a refusal (a planner configured for another tick_dt refuses every state) and a
    raise other than ValueError, a bug."""
    from merge_interfaces.msg import SpeedProfile
    from merge_supervisor.node import TickInputs
    from merge_world.ros_io import snapshot_to_msg
    from merge_world.scenes import make_snapshot
    node = _supervisor()
    try:
        if planner is not None:
            node.local_planner = planner
        snap = make_snapshot(ego_s=60.0, ego_v=11.0, cars=[])
        n = node.cfg.rollout_ticks
        c = TickInputs(world=snapshot_to_msg(snap), received=0.0, snapshot=snap,
                       rl=SpeedProfile(jerk_command=0.0, j=[0.0] * (n + 1)))
        node.check_rollout(c)
        assert c.rollout.unsafe is None and c.rollout.discourteous is None and not c.waiting_terminal
        assert c.terminal_ok is (planner is None)
        assert node.drops.counts == counted
    finally:
        node.destroy_node()


@pytest.mark.parametrize("fakes", [16, 32])   # with 33 the world input lets the bridge's stream go (hardening.md)
def test_a_burst_of_fake_streams_never_evicts_the_bridges_undecided_tick(ros, fakes):
    """The supervisor holds one undecided tick per stream its world input follows. A burst of 16 or 32 two-message fake
    streams (a jump and its confirmation each) while the bridge's tick 20 waits for its ST plan: the ticks that
    leave are those of the fake streams the input lets go, counted as evicted, and tick 20 is decided when its plan
    comes (the oldest pending tick left before: the bridge's, with no command and nothing counted)."""
    from merge_interfaces.msg import SpeedProfile
    from merge_world.ros_io import snapshot_to_msg
    from merge_world.scenes import make_snapshot
    from rclpy.serialization import serialize_message
    node = _supervisor("mode:=st", "terminal_plan:=service")
    sent = []
    node.cmd_pub = node.decision_pub = type("Capture", (), {"publish": lambda self, msg: sent.append(msg)})()

    def world(tick):
        return serialize_message(snapshot_to_msg(make_snapshot(ego_s=100.0, tick=tick)))

    def plan(tick):
        return SpeedProfile(episode_id=0, tick=tick, t=[0.0, 0.2], s=[100.0, 103.0], v=[15.0, 15.0], a=[0.0, 0.0],
                            j=[0.0, 0.0], feasible=True, jerk_command=0.5)
    try:
        for tick in range(20):
            node.on_world(world(tick))
            node.on_plan(plan(tick), "st")
        node.on_world(world(20))
        for i in range(fakes):
            node.on_world(world(1000 + 10 * i))
            node.on_world(world(1001 + 10 * i))
        node.on_plan(plan(20), "st")
        assert [m.tick for m in sent if hasattr(m, "rule")][-1] == 20
        assert node.drops.counts == {"unconfirmed_jump": fakes, "evicted": fakes - 15}
    finally:
        node.destroy_node()


def test_a_terminal_planner_on_another_tick_refuses_every_rollout_and_says_so(ros):
    """A 10 Hz integration that set the ST planner node's tick_dt but not the supervisor's local copy of it: the
    terminal plan of every safe rollout is refused, counted as terminal_refused (before: an error line alone, and
    every tick an 'rl_terminal_unsafe' that blamed the policy)."""
    from merge_interfaces.msg import SpeedProfile
    from merge_supervisor.node import TickInputs
    from merge_world.ros_io import snapshot_to_msg
    from merge_world.scenes import make_snapshot
    node = _supervisor("terminal_planner_overrides:=['tick_dt:=0.1']")
    try:
        assert node.local_planner.cfg.tick_dt == 0.1
        snap = make_snapshot(ego_s=60.0, ego_v=11.0, cars=[])   # dt 0.2
        n = node.cfg.rollout_ticks
        c = TickInputs(world=snapshot_to_msg(snap), received=0.0, snapshot=snap,
                       rl=SpeedProfile(jerk_command=0.0, j=[0.0] * (n + 1)))
        node.check_rollout(c)
        assert c.terminal_ok is False and node.drops.counts == {"terminal_refused": 1}
    finally:
        node.destroy_node()
