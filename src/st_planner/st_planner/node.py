"""st_planner node: the S-T planner behind the planner contract (merge_world.planner_node.PlannerNode).

In: /merge/world_state (WorldState). Out: /merge/st_plan (SpeedProfile, planner "st"); with publish_command, also
/merge/jerk_command (the ST agent alone). Service /merge/st_plan_from_state (PlanFromState). Parameters: the node
keys of PlannerNodeParams and every scalar field of STPlannerConfig; the limits and f-hat come from the shared
vehicle model.
"""
from __future__ import annotations

from merge_world.planner_node import NODE_KEYS, PlannerNode
from merge_world.ros_io import run_node

from .config import STPlannerConfig
from .planner import STPlanner


def make_planner(config: STPlannerConfig, vehicle=None) -> STPlanner:
    return STPlanner(config)


def planner_from_params(params: dict, vehicle) -> STPlanner:
    """The planner a st_planner node with these ROS parameters runs (the merge supervisor's terminal_planner
    plug-in: the same plan in its process, without a DDS round trip)."""
    return STPlanner(STPlannerConfig.from_dict({k: v for k, v in params.items() if k not in NODE_KEYS}, vehicle))


class STPlannerNode(PlannerNode):
    def __init__(self) -> None:
        super().__init__("st_planner", "st", STPlannerConfig, make_planner)


def main(args=None) -> int:
    return run_node(STPlannerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
