"""The route a node accepts (merge_world.ros_io.path_from_route), as plain Python: the bridge's own route, and the
ones refused with the reason: a polyline that does not cover s from 0 to goal_s (past its ends a rollout would see
the ego stand still), a single point, coordinates beyond the world states' limit."""
from __future__ import annotations

import numpy as np
import pytest

from merge_world.ros_io import path_from_route, route_to_msg
from merge_world.world import EgoPath


def route(s, x=None, y=None, merge_s=144.8, goal_s=211.5):
    s = np.asarray(s, dtype=float)
    path = EgoPath(s, np.asarray(x if x is not None else s - 160.0, dtype=float),
                   np.asarray(y if y is not None else np.zeros_like(s), dtype=float))
    return route_to_msg(path, merge_s, goal_s)


def test_the_bridges_route_is_accepted():
    from sumo_bridge.simulation import MergeSimulation
    g = MergeSimulation().route()
    path = path_from_route(route_to_msg(g.path, g.merge_s, g.goal_s))
    assert np.array_equal(path.s_points, g.path.s_points)


@pytest.mark.parametrize("msg, named", [
    (route([0.0, 200.0]), r"must cover s from 0 to goal_s \(211\.5 m\).*from 0\.0 to 200\.0"),
    (route([5.0, 300.0]), r"must cover s from 0 to goal_s.*from 5\.0 to 300\.0"),
    (route([0.0], [0.0], [0.0]), r"with 2 points at least; it has 1"),
    (route([0.0, 300.0], [0.0, 3e5]), r"coordinates beyond the world states' limit \(100000 m\)"),
])
def test_a_route_that_cannot_serve_the_episode_is_refused_naming_why(msg, named):
    with pytest.raises(ValueError, match=named):
        path_from_route(msg)


class FakeNode:
    """What RouteInput uses of a node: a subscription (not made) and a logger that keeps its lines."""

    def __init__(self):
        self.lines = []

    def create_subscription(self, *args):
        return None

    def get_logger(self):
        node = self
        return type("Logger", (), {name: (lambda self, text, name=name: node.lines.append((name, text)))
                                   for name in ("info", "warning", "error")})()


def test_a_different_route_replaces_the_old_one_with_a_warning_and_the_same_one_again_is_quiet():
    """Every later tick is planned on the newest valid route: another writer's, or a new scenario's, replaces it,
    and the node says so (it was replaced in silence); the bridge's route sent again (transient local, a restart)
    changes nothing and says nothing."""
    from merge_world.ros_io import RouteInput
    node = FakeNode()
    inp = RouteInput(node, "/merge/route")
    inp.on_route(route([0.0, 300.0]))
    inp.on_route(route([0.0, 300.0]))
    assert [level for level, _ in node.lines] == ["info"]
    inp.on_route(route([0.0, 300.0], y=[0.0, 50.0]))
    assert node.lines[-1][0] == "warning" and node.lines[-1][1].startswith("route replaced")
    assert inp.path.y_points[-1] == 50.0
