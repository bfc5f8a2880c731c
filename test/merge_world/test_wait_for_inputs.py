"""A node waits for its readers and writers before it subscribes to its trigger input
(merge_world.ros_io.subscribe_when_connected), and its log says what is still missing and the topic as remapped, as
plain Python with a stand-in node (no graph)."""
from __future__ import annotations

from merge_world import ros_io


class StandInNode:
    """What subscribe_when_connected uses of a node: a timer (called by hand), a remapping, a logger, a subscription."""

    def __init__(self):
        self.lines, self.subscribed, self.poll = [], [], None

    def create_timer(self, period, callback):
        self.poll = callback
        return type("Timer", (), {"cancel": lambda self: None})()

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
