"""merge_world.scene.Scene -> a Foxglove SceneUpdate (foxglove.messages; the SDK encodes it on its channel).

Entities, all in the scene's frame ("map"), each replaced by the next update of the same id:
  route      grey line strip; a red cylinder at the merge point
  ego        green cube, yawed along the route, with the label (episode, tick, speed, the latest rule) above it
  cars       one white cube per highway car, ids "car/1".. in message order; cars that left the sensor range are
             deleted by the update's leading deletion of every entity, so nothing lingers
  plan/TOPIC one line strip per current plan (ST blue, RL orange, others magenta), 0.3 m above the road
"""
from __future__ import annotations

import math

from foxglove.messages import (Color, CubePrimitive, CylinderPrimitive, LinePrimitive, LinePrimitiveLineType, Point3,
                               Pose, Quaternion, SceneEntity, SceneEntityDeletion, SceneEntityDeletionType,
                               SceneUpdate, TextPrimitive, Timestamp, Vector3)

from merge_world.scene import Scene

EGO, CAR, ROUTE, MERGE = (0.1, 0.9, 0.2, 1.0), (1.0, 1.0, 1.0, 1.0), (0.5, 0.5, 0.5, 0.8), (0.9, 0.1, 0.1, 0.8)
PLAN_COLORS = {"st": (0.2, 0.4, 1.0, 1.0), "rl": (1.0, 0.55, 0.0, 1.0)}
OTHER_PLAN = (0.9, 0.2, 0.9, 1.0)


def _color(rgba) -> Color:
    return Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])


def _pose(x: float, y: float, z: float, yaw: float = 0.0) -> Pose:
    return Pose(position=Vector3(x=x, y=y, z=z),
                orientation=Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0)))


def _line(points, z: float, thickness: float, rgba) -> LinePrimitive:
    return LinePrimitive(type=LinePrimitiveLineType.LineStrip, pose=_pose(0.0, 0.0, 0.0), thickness=thickness,
                         scale_invariant=False, points=[Point3(x=float(x), y=float(y), z=z) for x, y in points],
                         color=_color(rgba))


def scene_update(scene: Scene, stamp_ns: int) -> SceneUpdate:
    stamp = Timestamp(sec=stamp_ns // 1_000_000_000, nsec=stamp_ns % 1_000_000_000)

    def entity(eid: str, **primitives) -> SceneEntity:
        return SceneEntity(timestamp=stamp, frame_id=scene.frame_id, id=eid, **primitives)

    entities = []
    route, plans = scene.lines[0], scene.lines[1:]
    merge = []
    if scene.merge is not None:
        merge = [CylinderPrimitive(pose=_pose(scene.merge[0], scene.merge[1], 1.0), size=Vector3(x=1.0, y=1.0, z=2.0),
                                   bottom_scale=1.0, top_scale=1.0, color=_color(MERGE))]
    entities.append(entity("route", lines=[_line(route.points, 0.0, 0.2, ROUTE)], cylinders=merge))
    for box in scene.boxes:
        cube = CubePrimitive(pose=_pose(box.x, box.y, box.height / 2, box.yaw),
                             size=Vector3(x=box.length, y=box.width, z=box.height),
                             color=_color(EGO if box.role == "ego" else CAR))
        if box.role == "ego":
            text = TextPrimitive(pose=_pose(scene.label_at[0], scene.label_at[1], 4.0), billboard=True, font_size=14.0,
                                 scale_invariant=True, color=_color(EGO), text=scene.label)
            entities.append(entity("ego", cubes=[cube], texts=[text]))
        else:
            entities.append(entity(f"car/{box.index}", cubes=[cube]))
    for line in plans:
        entities.append(entity(f"plan{line.topic}", lines=[_line(line.points, 0.3, 0.35,
                                                                 PLAN_COLORS.get(line.role, OTHER_PLAN))]))
    return SceneUpdate(deletions=[SceneEntityDeletion(timestamp=stamp, type=SceneEntityDeletionType.All, id="")],
                       entities=entities)
