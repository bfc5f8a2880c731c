"""Where the ego's route joins the highway, read from the .net.xml with sumolib (no running simulation needed). The
bridge publishes the result as the route message (/merge/route); no node reads the network file itself."""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from .scenario import ScenarioParams
from merge_world.world import EgoPath

HW_IN_LANE, HW_OUT_LANE, RAMP_LANE = "hw_in_0", "hw_out_0", "ramp_0"
HW_JUNCTION_LANE = ":merge_1_0"    # the highway's lane through the merge junction
RAMP_JUNCTION_LANE = ":merge_0_0"  # the ramp's lane through the merge junction


@dataclass(frozen=True)
class RouteGeometry:
    s_offset: float    # m: a highway car at x has path coordinate s = s_offset + x
    merge_s: float     # m: path coordinate where the ramp's lane comes within conflict_lateral of the highway's
    conflict_s: float  # m: path coordinate of the junction's entry, where the highway drivers start to yield
    junction_s: float  # m: path coordinate of the start of the highway past the junction (hw_out)
    goal_s: float      # m: junction_s + merge_distance
    hw_in_x0: float    # m: x of the highway's upstream end
    hw_in_x1: float    # m: x where the highway enters the junction
    hw_out_x0: float   # m: x where the highway leaves the junction
    hw_out_x1: float   # m: x of the highway's downstream end
    path: EgoPath


def route_geometry(net_file: str | Path, params: ScenarioParams) -> RouteGeometry:
    return _route_geometry(str(net_file), params.merge_distance, params.conflict_lateral)


@lru_cache(maxsize=8)
def _route_geometry(net_file: str, merge_distance: float, conflict_lateral: float) -> RouteGeometry:
    import sumolib
    net = sumolib.net.readNet(net_file, withInternal=True)

    def shape(lane_id):
        return [tuple(p) for p in net.getLane(lane_id).getShape()]

    ramp, junction, hw_in, hw_out = (shape(i) for i in (RAMP_LANE, RAMP_JUNCTION_LANE, HW_IN_LANE, HW_OUT_LANE))
    ramp_len = net.getLane(RAMP_LANE).getLength()
    junction_len = net.getLane(RAMP_JUNCTION_LANE).getLength()
    junction_s = ramp_len + junction_len
    # the ego path polyline (ramp, the ramp's junction lane, the highway past the junction), each lane's arc length
    # rescaled to SUMO's lane length so that s agrees with the ego's odometer (vehicle.getDistance)
    pieces, s_parts, s0 = [], [], 0.0
    for pts, length in ((ramp, ramp_len), (junction, junction_len), (hw_out, None)):
        xy = np.array(pts, dtype=float)
        arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
        if length is not None:
            arc *= length / arc[-1]
        if pieces:  # drop the shared first point
            xy, arc = xy[1:], arc[1:]
        pieces.append(xy)
        s_parts.append(s0 + arc)
        s0 = s0 + (arc[-1] if length is None else length)
    xy = np.vstack(pieces)
    path = EgoPath(np.concatenate(s_parts), xy[:, 0].copy(), xy[:, 1].copy())
    hw_y = hw_out[0][1]
    merge_s = junction_s
    for s in np.arange(0.0, junction_s, 0.05):
        if abs(path.xy(s)[1] - hw_y) <= conflict_lateral:
            merge_s = float(s)
            break
    return RouteGeometry(s_offset=junction_s - hw_out[0][0], merge_s=merge_s, conflict_s=min(ramp_len, merge_s),
                         junction_s=junction_s,
                         goal_s=junction_s + merge_distance, hw_in_x0=hw_in[0][0], hw_in_x1=hw_in[-1][0],
                         hw_out_x0=hw_out[0][0], hw_out_x1=hw_out[-1][0], path=path)
