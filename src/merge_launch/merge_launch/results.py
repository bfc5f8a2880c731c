"""What the launcher reads of the run: each episode's EpisodeResult (printed as it comes), and the run ticks
(/clock) when an action needs them."""
from __future__ import annotations

OUTCOME = {1: "merged", 2: "crashed", 3: "timed_out"}


def result_of(msg) -> dict:
    """An EpisodeResult as the run's JSON holds it."""
    r = {"episode_id": msg.episode_id, "seed": msg.seed, "traffic_model": msg.traffic_model,
         "outcome": OUTCOME.get(msg.outcome, "unknown"), "ticks": msg.ticks, "time_to_merge": msg.time_to_merge,
         "mean_abs_jerk": msg.mean_abs_jerk, "min_gap": msg.min_gap, "max_highway_brake": msg.max_highway_brake,
         "initial_speed": msg.initial_speed, "fallback_commands": msg.fallback_commands,
         "rejected_commands": msg.rejected_commands, "degraded_commands": msg.degraded_commands,
         "degraded": msg.degraded, "imposed_max_brake": msg.imposed_max_brake,
         "hard_braking_cars": msg.hard_braking_cars, "imposed_at_limit": msg.imposed_at_limit,
         "follower_standstill": msg.follower_standstill}
    # what drove the ticks, as the bridge applied them (no separate monitor of the decisions that could miss some):
    # the supervisor's rule per commanded tick, the bridge's fallbacks counted in fallback_commands
    r["rules"] = {k: n for k, n in zip(msg.command_reasons, msg.command_reason_counts) if k != "bridge_fallback"}
    r["dropped_inputs"] = dict(zip(msg.dropped_input_reasons, msg.dropped_input_counts))   # the input guard's
    return r


def episode_line(n: int, r: dict) -> str:
    ttm = f"{r['time_to_merge']:6.1f}s" if r["outcome"] == "merged" else "     - "
    return (f"episode {n:3d}  seed {r['seed']:6d}  {r['outcome']:9s}  time to merge {ttm}  "
            f"mean|jerk| {r['mean_abs_jerk']:.3f}  closest gap {r['min_gap']:6.2f} m  fallbacks {r['fallback_commands']}"
            + (f"  DEGRADED ({r['degraded_commands']} planner-fallback commands)" if r["degraded"] else "")
            + (f"  dropped inputs {sum(r['dropped_inputs'].values())}" if r["dropped_inputs"] else ""))


class ResultCollector:
    """The launcher's own ROS node: subscribes the episode results (and /clock with ``ticks``)."""

    def __init__(self, ticks: bool = False) -> None:
        import rclpy
        from merge_interfaces.msg import EpisodeResult
        from merge_world.topics import RESULT_TOPIC
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        self.results: list[dict] = []
        self.ticks = 0
        rclpy.init(args=[])  # our own argv is not ROS arguments
        self.node = rclpy.create_node("merge_run")
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(EpisodeResult, RESULT_TOPIC, self.on_result, qos)
        # a Python callback every tick costs about 0.1 of a core, taken from the graph on a 2-core machine: /clock
        # only when an action acts on run ticks
        if ticks:
            self.node.create_subscription(Clock, "/clock", self.on_clock, qos)

    def on_result(self, msg) -> None:
        self.results.append(result_of(msg))
        print(episode_line(len(self.results), self.results[-1]), flush=True)

    def on_clock(self, _msg) -> None:
        self.ticks += 1

    def spin(self, timeout: float) -> None:
        import rclpy
        from rclpy.executors import ExternalShutdownException
        try:
            rclpy.spin_once(self.node, timeout_sec=timeout)
        except ExternalShutdownException:
            raise KeyboardInterrupt from None

    def close(self) -> None:
        import rclpy
        self.node.destroy_node()
        rclpy.try_shutdown()


def summary_of(results: list[dict], title: str) -> tuple[dict, str]:
    """(the figures: summarize()'s with the dropped inputs, the console table)."""
    from sumo_bridge.metrics import format_summary, summarize
    figures = summarize(results)
    dropped: dict[str, int] = {}
    for r in results:
        for k, n in r["dropped_inputs"].items():
            dropped[k] = dropped.get(k, 0) + n
    figures["dropped_inputs"] = dropped
    text = format_summary(figures, title)
    if dropped:
        text += "\n  dropped inputs   " + ", ".join(f"{k} {n}" for k, n in sorted(dropped.items()))
    return figures, text
