"""gap_planner node: the IDM-style gap follower behind the planner contract (docs/interface.md).

Same topics, service and behaviour on bad input as st_planner (it is the same merge_world PlannerNode), planner
name "gap_seeking": put it in place of st_planner by configuration alone (config/graph.yaml agent `combined_gap`).
"""
from __future__ import annotations

from merge_world.planner_node import PlannerNode
from merge_world.ros_io import run_node

from .planner import GapPlanner, GapPlannerConfig


class GapPlannerNode(PlannerNode):
    def __init__(self) -> None:
        super().__init__("gap_planner", "gap_seeking", GapPlannerConfig, GapPlanner)


def main(args=None) -> int:
    return run_node(GapPlannerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
