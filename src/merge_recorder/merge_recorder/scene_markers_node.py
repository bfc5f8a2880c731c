"""scene_markers node: the merge scene as visualization_msgs/MarkerArray on /merge/markers, for Foxglove's 3D panel.

In: /merge/world_state (WorldState), /merge/route (EgoRoute, latched), the plan topics (SpeedProfile; default
/merge/st_plan and /merge/rl_plan).
Out: /merge/markers, one MarkerArray per world state, frame "map" (the SUMO network frame, metres):
  ns "route"    LINE_STRIP: the ego's route (grey)
  ns "vehicles" CUBE per car, centred half a length behind the front bumper (x, y are front-bumper centres):
                the ego green, yawed along its route; highway cars white, along +x
  ns "plans"    LINE_STRIP per plan topic along the ego's route: (x, y) = path.xy(s_i) of the plan's samples
                (st blue, rl orange, others magenta); drawn while the plan's episode is the current one
  ns "label"    TEXT_VIEW_FACING above the ego: episode, tick, speed
The first marker of every array is DELETEALL, so cars that left the sensor range disappear.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from geometry_msgs.msg import Point
from merge_interfaces.msg import SpeedProfile, WorldState
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from merge_world.ros_io import RouteInput, load_params, param, run_node, subscribe_when_connected
from merge_world.scene import scene_of
from merge_world.topics import MARKER_TOPIC, RL_PLAN_TOPIC, ROUTE_TOPIC, ST_PLAN_TOPIC, WORLD_TOPIC

GREEN = (0.1, 0.9, 0.2, 1.0)
WHITE = (1.0, 1.0, 1.0, 1.0)
GREY = (0.5, 0.5, 0.5, 0.8)
PLAN_COLORS = {"st": (0.2, 0.4, 1.0, 1.0), "rl": (1.0, 0.55, 0.0, 1.0)}
OTHER_PLAN = (0.9, 0.2, 0.9, 1.0)


@dataclass(frozen=True)
class SceneMarkerParams:
    world_topic: str = param(WORLD_TOPIC, "input: the world state (WorldState)")
    route_topic: str = param(ROUTE_TOPIC, "input, latched: the ego's route (EgoRoute)")
    plan_topics: list[str] = param(None, "inputs: the plans to draw (SpeedProfile)",
                                   default_factory=lambda: [ST_PLAN_TOPIC, RL_PLAN_TOPIC])
    marker_topic: str = param(MARKER_TOPIC, "output: the scene (visualization_msgs/MarkerArray)")
    max_plan_age_ticks: int = param(5, "a plan older than this many ticks of the current episode is not drawn")


def _color(rgba) -> ColorRGBA:
    return ColorRGBA(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]), a=float(rgba[3]))


def _yaw_quat(marker: Marker, yaw: float) -> None:
    marker.pose.orientation.z = math.sin(yaw / 2.0)
    marker.pose.orientation.w = math.cos(yaw / 2.0)


def scene_markers(world: WorldState, plans: dict, path, max_plan_age_ticks: int = 5) -> MarkerArray:
    """The MarkerArray of one world state and the latest plan per topic (a dict topic -> SpeedProfile)."""
    scene = scene_of(world, plans, path, max_plan_age_ticks=max_plan_age_ticks)
    out = MarkerArray()
    header = world.header
    header.frame_id = scene.frame_id

    def marker(ns: str, mid: int, mtype: int) -> Marker:
        m = Marker(ns=ns, id=mid, type=mtype, action=Marker.ADD)
        m.header = header
        m.pose.orientation.w = 1.0
        return m

    clear = Marker(action=Marker.DELETEALL)
    clear.header = header
    out.markers.append(clear)
    route, plan_lines = scene.lines[0], scene.lines[1:]
    m = marker("route", 0, Marker.LINE_STRIP)
    m.scale.x = 0.2
    m.color = _color(GREY)
    m.points = [Point(x=x, y=y, z=0.0) for x, y in route.points]
    out.markers.append(m)
    for box in scene.boxes:
        m = marker("vehicles", box.index, Marker.CUBE)
        m.pose.position.x, m.pose.position.y, m.pose.position.z = box.x, box.y, box.height / 2
        if box.yaw:
            _yaw_quat(m, box.yaw)
        m.scale.x, m.scale.y, m.scale.z = box.length, box.width, box.height
        m.color = _color(GREEN if box.role == "ego" else WHITE)
        out.markers.append(m)
    topics = sorted(plans)
    for line in plan_lines:
        m = marker("plans", topics.index(line.topic), Marker.LINE_STRIP)
        m.scale.x = 0.35
        m.color = _color(PLAN_COLORS.get(line.role, OTHER_PLAN))
        m.points = [Point(x=float(x), y=float(y), z=0.3) for x, y in line.points]
        out.markers.append(m)
    label = marker("label", 0, Marker.TEXT_VIEW_FACING)
    label.pose.position.x, label.pose.position.y, label.pose.position.z = *scene.label_at, 4.0
    label.scale.z = 1.5
    label.color = _color(GREEN)
    label.text = scene.label
    out.markers.append(label)
    return out


class SceneMarkers(Node):
    def __init__(self) -> None:
        super().__init__("scene_markers")
        self.p = load_params(self, SceneMarkerParams)
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.route = RouteInput(self, self.p.route_topic)
        self.pub = self.create_publisher(MarkerArray, self.p.marker_topic, qos)
        self.plans: dict[str, SpeedProfile | None] = {t: None for t in self.p.plan_topics}
        subscribe_when_connected(self, lambda: [] if self.route.path is not None else ["the route"], WorldState,
                                 self.p.world_topic, self.on_world, qos)
        for t in self.p.plan_topics:
            self.create_subscription(SpeedProfile, t, lambda msg, t=t: self.plans.__setitem__(t, msg), qos)

    def on_world(self, msg: WorldState) -> None:
        try:
            self.pub.publish(scene_markers(msg, self.plans, self.route.path, self.p.max_plan_age_ticks))
        except Exception as exc:  # noqa: BLE001 - a visualisation must never take the graph down
            self.get_logger().error(f"cannot draw tick {msg.tick}: {type(exc).__name__}: {exc}",
                                    throttle_duration_sec=2.0)


def main(args=None) -> int:
    return run_node(SceneMarkers, args)


if __name__ == "__main__":
    raise SystemExit(main())
