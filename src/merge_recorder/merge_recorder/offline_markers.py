"""Scene markers drawn after the run: /merge/markers added to a closed recording from its own world states and plans.

The live scene_markers node costs the lockstep graph about 2 ms of CPU a tick on a 2-core machine (building a
MarkerArray in Python for every world state), more than the bridge itself. A recording holds everything the markers
are drawn from, so ``merge_run`` records without the node and calls :func:`add_scene_markers` once the
recorder has closed the file: the same ``scene_markers`` drawing, one MarkerArray per world state at the world
state's log time, with the plan that answers that tick (else the latest one at most ``max_plan_age_ticks`` older,
as the live node draws). The file is rewritten beside the original and moved over it only when complete, so a
failure leaves the recording as it was.
"""
from __future__ import annotations

import os
import time
from pathlib import Path

from .mcap_io import RecordedMessage, RecordingError, iter_decoded, load_recording, scan, write_recording

MARKER_SCHEMA = "visualization_msgs/msg/MarkerArray"


def add_scene_markers(path: str | Path, world_topic: str = "/merge/world_state", route_topic: str = "/merge/route",
                      plan_topics: tuple[str, ...] = ("/merge/st_plan", "/merge/rl_plan"),
                      marker_topic: str = "/merge/markers", max_plan_age_ticks: int = 5) -> dict:
    """Add ``marker_topic`` to the complete recording at ``path`` (in place). Returns counts and the time taken.
    A recording that already has the topic is left alone (``added`` = 0)."""
    from rclpy.serialization import serialize_message

    from merge_world.ros_io import path_from_route

    from .scene_markers_node import scene_markers
    t0 = time.perf_counter()
    path = Path(path)
    rec = load_recording(path)   # RecordingError (with what is readable) for a truncated file: nothing is changed
    if any(m.topic == marker_topic for m in rec.messages):
        return {"added": 0, "seconds": time.perf_counter() - t0, "reason": f"{marker_topic} already recorded"}
    plans: dict[tuple[str, int], dict[int, object]] = {}
    for m, msg in iter_decoded(rec, plan_topics):
        plans.setdefault((m.topic, msg.episode_id), {})[msg.tick] = msg
    routes = [msg for _, msg in iter_decoded(rec, [route_topic])]
    if not routes:
        return {"added": 0, "seconds": time.perf_counter() - t0, "reason": f"no {route_topic} in the recording"}
    route = path_from_route(routes[-1])
    extra = []
    for m, world in iter_decoded(rec, [world_topic]):
        drawn = {}
        for topic in plan_topics:
            by_tick = plans.get((topic, world.episode_id), {})
            drawn[topic] = next((by_tick[k] for k in range(world.tick, world.tick - max_plan_age_ticks - 1, -1)
                                 if k in by_tick), None)
        data = serialize_message(scene_markers(world, drawn, route, max_plan_age_ticks))
        extra.append(RecordedMessage(marker_topic, MARKER_SCHEMA, m.log_time, m.log_time, data))
    if not extra:
        return {"added": 0, "seconds": time.perf_counter() - t0, "reason": f"no {world_topic} in the recording"}
    tmp = path.with_name(path.name + ".markers.tmp")
    try:
        write_recording(rec, tmp, extra, library="merge_recorder/offline_markers", metadata={"scene_markers": {
            "drawn": "offline, after the run (merge_recorder.offline_markers)", "topic": marker_topic,
            "arrays": str(len(extra)), "world_topic": world_topic, "plan_topics": ",".join(plan_topics)}})
        if len(scan(tmp, keep_messages=False).messages) != len(rec.messages) + len(extra):
            raise RecordingError(f"{tmp}: rewritten recording lost messages; {path} left as it was")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return {"added": len(extra), "seconds": time.perf_counter() - t0}
