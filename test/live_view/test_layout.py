"""The shipped Foxglove layout names only topics the graph publishes and fields their messages have, so that every
panel shows data, live and in a recording."""
from __future__ import annotations

import json
import re

from merge_live_view.node import LiveViewParams
from merge_recorder.recorder_node import DEFAULT_TOPICS
from merge_world.config import share_file
from merge_world.msg_types import import_message_type

TOPIC_TYPES = dict(spec.split(":", 1) for spec in DEFAULT_TOPICS)


def layout() -> dict:
    return json.loads(share_file("merge_live_view", "config/merge.foxglove-layout.json").read_text())


def message_paths(node) -> list[str]:
    """Every Foxglove message path ("/topic.field.sub[:]") in a panel config."""
    if isinstance(node, dict):
        return [p for v in node.values() for p in message_paths(v)]
    if isinstance(node, list):
        return [p for v in node for p in message_paths(v)]
    return [node] if isinstance(node, str) and re.match(r"^/[\w/]+\.", node) else []


def test_every_message_path_of_the_layout_is_a_field_of_its_topic():
    paths = message_paths(layout()["configById"])
    assert len(paths) >= 8, paths
    for path in paths:
        topic, *fields = path.split(".")
        assert topic in TOPIC_TYPES, f"{path}: {topic} is not a topic of the graph ({sorted(TOPIC_TYPES)})"
        msg = import_message_type(TOPIC_TYPES[topic])()
        for f in fields:
            name = f.removesuffix("[:]")
            assert hasattr(msg, name), f"{path}: {type(msg).__name__} has no field {name}"
            msg = getattr(msg, name)


def test_the_3d_panel_shows_the_live_scene_and_a_recording_s_markers():
    panels = layout()["configById"]
    scene = [c for k, c in panels.items() if k.startswith("3D!")]
    assert len(scene) == 1
    assert set(scene[0]["topics"]) == {LiveViewParams().scene_topic, "/merge/markers"}
    ids = set(panels)

    def leaves(node):
        return [node] if isinstance(node, str) else [x for k in ("first", "second") for x in leaves(node[k])]
    assert set(leaves(layout()["layout"])) == ids, "a panel is configured but not placed, or placed but not configured"
