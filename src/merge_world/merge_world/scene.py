"""What a view of the merge scene draws, in the map frame (the SUMO network frame, metres): one implementation for
the MarkerArray of merge_recorder's scene_markers and the Foxglove scene entities of merge_live_view.

  boxes   the ego (yawed along its route) and every highway car (along +x), centred half a length behind the front
          bumper (x, y of a vehicle are its front-bumper centre)
  lines   the ego's route, and each plan along it: (x, y) = path.xy(s_i) of the plan's samples, while the plan
          answers the current episode and is at most ``max_plan_age_ticks`` ticks old
  merge   the merge (conflict) point on the route
  label   above the ego: episode, tick, speed, and the supervisor's latest controller and rule

Works on the generated message classes (WorldState, SpeedProfile, MergeDecision) without importing rclpy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from .traffic_sensing import NO_POLICY_REASON

CAR_WIDTH, CAR_HEIGHT = 1.8, 1.5   # m: a WorldState gives the cars' lengths only
MAX_LINE_POINTS = 2000             # a longer route or plan is drawn with every k-th point (and its last)
MAX_BOXES = 500                    # cars beyond these (message order) are not drawn


@dataclass(frozen=True)
class Box:
    role: str            # "ego" or "car"
    index: int           # 0 for the ego, 1.. for the cars in message order
    x: float             # m, centre
    y: float
    yaw: float           # rad
    length: float        # m
    width: float = CAR_WIDTH
    height: float = CAR_HEIGHT


@dataclass(frozen=True)
class Polyline:
    role: str                          # "route", or the plan's planner ("st", "rl", ...)
    topic: str                         # the plan's topic ("" for the route)
    points: list[tuple[float, float]]  # m, map frame


@dataclass
class Scene:
    frame_id: str
    boxes: list[Box] = field(default_factory=list)
    lines: list[Polyline] = field(default_factory=list)
    merge: tuple[float, float] | None = None
    label: str = ""
    label_at: tuple[float, float] = (0.0, 0.0)
    dropped: int = 0     # vehicles and points not drawn: not finite, or beyond the caps


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


def _thin(points: list) -> list:
    """At most MAX_LINE_POINTS of a polyline, its ends kept: what a view draws of an adversarially long one."""
    if len(points) <= MAX_LINE_POINTS:
        return points
    step = -(-len(points) // MAX_LINE_POINTS)
    return points[::step] + ([points[-1]] if (len(points) - 1) % step else [])


def path_yaw(path, s: float) -> float:
    x0, y0 = path.xy(s - 0.5)
    x1, y1 = path.xy(s + 0.5)
    return math.atan2(y1 - y0, x1 - x0)


def plan_is_current(plan, world, max_plan_age_ticks: int) -> bool:
    return (plan is not None and plan.episode_id == world.episode_id and len(plan.s) > 0
            and plan.tick <= world.tick and world.tick - plan.tick <= max_plan_age_ticks)


def scene_of(world, plans: dict, path, merge_s: float | None = None, decision=None,
             max_plan_age_ticks: int = 5) -> Scene:
    """The scene of one world state, the latest plan per topic (topic -> SpeedProfile or None), the route's path
    (merge_world.world.EgoPath) and merge point, and the latest MergeDecision of the episode
    (the decision of this tick comes after its world state, so the label shows the last one decided)."""
    scene = Scene(frame_id=world.header.frame_id or "map")
    n = len(path.x_points)
    step = -(-n // MAX_LINE_POINTS)
    kept = list(range(0, n, step)) + ([n - 1] if (n - 1) % step else [])
    scene.lines.append(Polyline("route", "", [(float(path.x_points[i]), float(path.y_points[i])) for i in kept]))
    e = world.ego
    if _finite(e.s, e.length):
        cx, cy = path.xy(e.s - e.length / 2.0)
        scene.boxes.append(Box("ego", 0, float(cx), float(cy), path_yaw(path, e.s), float(e.length)))
    else:
        scene.dropped += 1
    for i, v in enumerate(world.vehicles[:MAX_BOXES], start=1):
        if _finite(v.x, v.y, v.length):
            scene.boxes.append(Box("car", i, float(v.x - v.length / 2.0), float(v.y), 0.0, float(v.length)))
        else:
            scene.dropped += 1
    scene.dropped += max(0, len(world.vehicles) - MAX_BOXES)
    for topic, plan in sorted(plans.items()):
        if plan_is_current(plan, world, max_plan_age_ticks) \
                and not str(getattr(plan, "reason", "")).startswith(NO_POLICY_REASON):
            samples = _thin([float(s) for s in plan.s])
            finite = [s for s in samples if math.isfinite(s)]
            scene.dropped += len(samples) - len(finite)
            # the planner's kind ("rl" of "rl:heavy", the switch's policy) picks the colour
            scene.lines.append(Polyline(str(plan.planner).split(":")[0], topic, [path.xy(s) for s in finite]))
    if merge_s is not None:
        scene.merge = path.xy(float(merge_s))
    scene.label = f"ep {world.episode_id} tick {world.tick}  v {e.speed:.1f} m/s"
    if decision is not None and decision.episode_id == world.episode_id:   # the answer to an earlier tick
        scene.label += f"  tick {decision.tick}: {decision.controller} ({decision.rule})"
    scene.label_at = (float(e.x), float(e.y))
    return scene
