"""A node waits for its readers and writers before it subscribes to its trigger input
(merge_world.ros_io.subscribe_when_connected), and its log and its health on /diagnostics (ros_io.HealthReport) say
what is still missing and the topic as remapped, as plain Python with a stand-in node (no graph)."""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.clock import Clock, ClockType

from merge_world import ros_io
from merge_world.guard import Drops


class StandInNode:
    """What subscribe_when_connected uses of a node: a timer (called by hand), a remapping, a logger, a subscription."""

    def __init__(self):
        self.lines, self.subscribed, self.poll, self.timers, self.sent = [], [], None, [], []

    def create_timer(self, period, callback, clock=None):
        self.timers.append((period, callback, clock))
        self.poll = callback
        return type("Timer", (), {"cancel": lambda self: None})()

    def create_publisher(self, msg_type, topic, qos):
        node = self
        return type("Publisher", (), {"topic_name": topic, "publish": lambda self, msg: node.sent.append(msg)})()

    def get_fully_qualified_name(self):
        return "/st_planner"

    def get_clock(self):
        return Clock()

    def destroy_timer(self, timer):
        pass

    def resolve_topic_name(self, topic):
        return {"/merge/world_state": "/perception/merge"}.get(topic, topic)

    def create_subscription(self, msg_type, topic, callback, qos, **kwargs):
        self.subscribed.append(topic)

    def get_logger(self):
        node = self
        return type("Logger", (), {level: (lambda self, text, level=level, **kw: node.lines.append((level, text)))
                                   for level in ("info", "warning")})()


def test_the_wait_names_what_is_missing_and_the_remapped_topic_then_subscribes(monkeypatch):
    missing = [["the route", "a writer of /merge/rl_plan"], ["a writer of /merge/rl_plan"], []]
    node = StandInNode()
    monkeypatch.setattr(ros_io.time, "monotonic", iter([0.0, 10.0, 70.0, 71.0]).__next__)
    ros_io.subscribe_when_connected(node, lambda: missing.pop(0), object, "/merge/world_state", None, None)
    node.poll()
    assert node.lines[-1] == ("info", "waiting for the route, a writer of /merge/rl_plan before subscribing to "
                                      "/perception/merge (10 s)")
    node.poll()
    assert node.lines[-1][0] == "warning" and node.lines[-1][1].startswith(
        "still waiting for a writer of /merge/rl_plan before subscribing to /perception/merge (70 s)")
    assert not node.subscribed
    node.poll()
    assert node.subscribed == ["/merge/world_state"]   # rcl applies the remapping to the subscription itself


def test_no_reader_names_the_outputs_until_one_has_a_reader():
    class Pub:
        def __init__(self, topic, readers):
            self.topic_name, self.readers = topic, readers

        def get_subscription_count(self):
            return self.readers
    assert ros_io.no_reader([Pub("/merge/st_plan", 0), None, Pub("/merge/jerk_command", 0)]) == \
        ["a reader of /merge/st_plan or /merge/jerk_command"]
    assert ros_io.no_reader([Pub("/merge/st_plan", 0), Pub("/merge/jerk_command", 1)]) == []


def test_the_health_on_diagnostics_says_what_the_node_waits_for_then_beats_and_reports_drops(monkeypatch):
    """WARN while waiting (what, and the topic as remapped), ERROR once it waited WAIT_WARNING_S, OK once
    subscribed, sent again every heartbeat without a change, and at once (WARN) when an input is dropped, with the
    running totals per reason; its timer runs on the steady clock, so it reports without /clock."""
    now = [0.0]
    monkeypatch.setattr(ros_io.time, "monotonic", lambda: now[0])
    node, drops = StandInNode(), Drops()
    health = ros_io.HealthReport(node, drops, period=0.1, heartbeat=1.0)
    period, report, clock = node.timers[0]
    assert (period, clock.clock_type) == (0.1, ClockType.STEADY_TIME)
    missing = [["the route"], ["the route"], []]
    ros_io.subscribe_when_connected(node, lambda: missing.pop(0), object, "/merge/world_state", None, None,
                                    health=health)
    assert node.timers[1][2].clock_type == ClockType.STEADY_TIME   # the wait too: no /clock comes before it ends
    assert health.status().level == DiagnosticStatus.WARN          # waiting from the start, before the first poll

    def sent_at(t):
        now[0] = t
        n = len(node.sent)
        report()
        return node.sent[-1].status[0] if len(node.sent) > n else None
    now[0] = 10.0
    node.poll()
    s = sent_at(10.0)
    assert (s.level, s.name, s.hardware_id) == (DiagnosticStatus.WARN, "/st_planner", "merge_stack")
    assert s.message == "waiting for the route before subscribing to /perception/merge (10 s): answers nothing " \
                        "until then"
    assert sent_at(10.5) is None                                      # no change, no heartbeat due
    now[0] = ros_io.WAIT_WARNING_S + 1.0
    node.poll()
    assert sent_at(now[0]).level == DiagnosticStatus.ERROR
    node.poll()
    assert node.subscribed == ["/merge/world_state"]
    s = sent_at(now[0] + 1.0)
    assert (s.level, s.message, list(s.values)) == (DiagnosticStatus.OK, "running; 0 inputs dropped", [])
    drops.add("non_finite: field 'speed' is nan")
    s = sent_at(now[0] + 0.1)                                         # at once, not at the next heartbeat
    assert s.level == DiagnosticStatus.WARN and s.message == "1 inputs dropped (1 new)"
    assert [(kv.key, kv.value) for kv in s.values] == [("non_finite", "1")]
    assert sent_at(now[0] + 0.5) is None
    s = sent_at(now[0] + 1.0)                                         # the heartbeat: healthy again, totals kept
    assert s.level == DiagnosticStatus.OK and [(kv.key, kv.value) for kv in s.values] == [("non_finite", "1")]
