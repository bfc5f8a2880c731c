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

CAR_WIDTH, CAR_HEIGHT = 1.8, 1.5   # m: a WorldState gives the cars' lengths only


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
    scene.lines.append(Polyline("route", "", [(float(x), float(y)) for x, y in zip(path.x_points, path.y_points)]))
    e = world.ego
    cx, cy = path.xy(e.s - e.length / 2.0)
    scene.boxes.append(Box("ego", 0, float(cx), float(cy), path_yaw(path, e.s), float(e.length)))
    for i, v in enumerate(world.vehicles, start=1):
        scene.boxes.append(Box("car", i, float(v.x - v.length / 2.0), float(v.y), 0.0, float(v.length)))
    for topic, plan in sorted(plans.items()):
        if plan_is_current(plan, world, max_plan_age_ticks):
            scene.lines.append(Polyline(plan.planner, topic, [path.xy(float(s)) for s in plan.s]))
    if merge_s is not None:
        scene.merge = path.xy(float(merge_s))
    scene.label = f"ep {world.episode_id} tick {world.tick}  v {e.speed:.1f} m/s"
    if decision is not None and decision.episode_id == world.episode_id:   # the answer to an earlier tick
        scene.label += f"  tick {decision.tick}: {decision.controller} ({decision.rule})"
    scene.label_at = (float(e.x), float(e.y))
    return scene
