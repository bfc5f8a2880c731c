"""gap_planner node: the IDM-style gap follower behind the ST planner's interface (docs/interface.md).

Same topics, service and behaviour on bad input as st_planner (it is the same PlannerNode), planner name
"gap_seeking": put it in place of st_planner by configuration alone (config/graph.yaml agent `combined_gap`).
"""
from __future__ import annotations

from st_planner.node import PlannerNode
from sumo_bridge.config import from_dict
from sumo_bridge.ros_io import run_node

from .planner import GapPlanner, GapPlannerConfig


class GapPlannerNode(PlannerNode):
    def __init__(self) -> None:
        super().__init__("gap_planner", "gap_seeking",
                         lambda cfg: GapPlanner(from_dict(GapPlannerConfig, cfg, "gap_planner")))


def main(args=None) -> int:
    return run_node(GapPlannerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
