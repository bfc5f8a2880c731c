"""ROS side of the bridge core: message <-> snapshot conversion, typed node parameters, and a node main().

Only nodes import this module; the cores stay ROS-free.
"""
from __future__ import annotations

import math
import os
import signal
import sys
import time
from typing import Callable, TypeVar

import rclpy
import rclpy.executors
from builtin_interfaces.msg import Time
from merge_interfaces.msg import VehicleState as VehicleStateMsg
from merge_interfaces.msg import WorldState
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from .config import ConfigError, from_dict
from .world import EgoPath, VehicleState, WorldSnapshot, validate_snapshot

T = TypeVar("T")
ROS_BUILTIN_PARAMS = {"use_sim_time", "start_type_description_service"}  # every rclpy node declares these


def to_time(t: float) -> Time:
    sec = int(math.floor(t))
    return Time(sec=sec, nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000)


def from_time(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _vehicle_msg(v: VehicleState, snap: WorldSnapshot) -> VehicleStateMsg:
    return VehicleStateMsg(id=v.id, x=float(v.x), y=float(v.y), s=float(v.s), speed=float(v.speed),
                           accel=float(v.accel), length=float(v.length), on_ego_path=bool(v.s > snap.merge_s))


def snapshot_to_msg(snap: WorldSnapshot, stamp: float | None = None) -> WorldState:
    msg = WorldState()
    msg.header.stamp = to_time(snap.time if stamp is None else stamp)
    msg.header.frame_id = "map"
    msg.episode_id = int(snap.episode_id)
    msg.tick = int(snap.tick)
    msg.dt = float(snap.dt)
    msg.merge_s = float(snap.merge_s)
    msg.goal_s = float(snap.goal_s)
    msg.sensor_range = float(snap.sensor_range)
    msg.ego = _vehicle_msg(snap.ego, snap)
    msg.vehicles = [_vehicle_msg(v, snap) for v in snap.others]
    return msg


def msg_to_snapshot(msg: WorldState, path: EgoPath | None = None, episode_time: float | None = None
                    ) -> WorldSnapshot:
    """Convert and validate; raises ValueError naming the bad field (NaN, negative speed, duplicate id, ...)."""
    def veh(m: VehicleStateMsg) -> VehicleState:
        return VehicleState(m.id, m.x, m.y, m.s, m.speed, m.accel, m.length)
    others = tuple(sorted((veh(v) for v in msg.vehicles), key=lambda c: c.s))
    t = round(msg.tick * msg.dt, 9) if episode_time is None else episode_time
    snap = WorldSnapshot(time=t, tick=int(msg.tick), episode_id=int(msg.episode_id), merge_s=msg.merge_s,
                         goal_s=msg.goal_s, ego=veh(msg.ego), others=others, dt=msg.dt,
                         sensor_range=msg.sensor_range, path=path)
    validate_snapshot(snap)
    return snap


def load_params(node: Node, cls: type[T]) -> T:
    """Read every parameter given to the node (params file, -p overrides) into dataclass ``cls``.

    The node must be created with automatically_declare_parameters_from_overrides=True; unknown keys, wrong types and
    out-of-range values raise ConfigError naming the key.
    """
    return from_dict(cls, all_params(node), node.get_name())


def subscribe_when_connected(node: Node, connected: Callable[[], bool], what: str, msg_type, topic: str, callback,
                             qos, **kwargs) -> None:
    """Create the subscription that drives ``node`` (its trigger input) once ``connected()`` holds: the node's outputs
    have readers and its other inputs writers, matched at the DDS level (publisher.get_subscription_count(),
    subscription.get_publisher_count()). A message sent on a link whose two ends have not matched yet is lost, so an
    upstream that waits for the readers of its topic before it publishes (the bridge's min_subscribers, the fault
    relay) so waits for the whole chain behind each of them. ``what`` names the wait in the log."""
    started = time.monotonic()   # wall time: the node's clock may be /clock, which the bridge has not started
    timer = None

    def poll() -> None:
        if not connected():
            waited = time.monotonic() - started
            node.get_logger().info(f"waiting for {what} before subscribing to {topic} ({waited:.0f} s)",
                                   throttle_duration_sec=5.0, skip_first=True)
            return
        timer.cancel()
        node.destroy_timer(timer)
        node.create_subscription(msg_type, topic, callback, qos, **kwargs)

    timer = node.create_timer(0.02, poll)


def subscribe_when_read(node: Node, outputs, msg_type, topic: str, callback, qos) -> None:
    """subscribe_when_connected for a node that answers on any of ``outputs`` (publishers; None entries skipped):
    it subscribes once one of them has a reader."""
    pubs = [p for p in outputs if p is not None]
    subscribe_when_connected(node, lambda: any(p.get_subscription_count() > 0 for p in pubs),
                             f"a reader of {' or '.join(p.topic_name for p in pubs)}", msg_type, topic, callback, qos)


EXECUTOR_ENV = "MERGE_ROS_EXECUTOR"


def make_executor():
    """The executor every node of the graph spins in: rclpy's SingleThreadedExecutor ("single"), or
    rclpy.experimental's EventsExecutor ("events": callbacks dispatched from C++, a fraction of the Python executor's
    per-callback overhead; the default: about a fifth off the graph's tick, scripts/bench.py). Chosen by the
    MERGE_ROS_EXECUTOR environment variable."""
    kind = os.environ.get(EXECUTOR_ENV, "events")
    if kind == "single":
        return rclpy.executors.SingleThreadedExecutor()
    if kind == "events":
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    raise ConfigError(f"{EXECUTOR_ENV} must be 'single' or 'events', got {kind!r}")


def stop_on_signals() -> dict:
    """SIGINT/SIGTERM set the returned dict's "stop" instead of raising KeyboardInterrupt inside whatever callback
    runs (the EventsExecutor logs that as FATAL): the spin loop ends between callbacks and the node shuts down
    cleanly. Pair with rclpy.init(signal_handler_options=SignalHandlerOptions.NO)."""
    flag = {"stop": False}

    def on_signal(signum, frame) -> None:
        flag["stop"] = True
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    return flag


def run_node(factory: Callable[[], Node], args=None) -> int:
    """ros2/examples-style main: init, spin, clean shutdown on Ctrl-C / SIGTERM / external shutdown, or when the node
    sets ``finished`` (then its ``exit_code``, if it has one, is the process's)."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signals = stop_on_signals()
    node = None
    code = 0
    try:
        node = factory()
        executor = make_executor()
        executor.add_node(node)
        # a loop of spin_once, not spin(): the EventsExecutor's spin() does not dispatch timers in this rclpy, and
        # a node ends its process by setting ``finished`` (no exception thrown through the executor)
        while rclpy.ok() and not signals["stop"] and not getattr(node, "finished", False):
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ConfigError as exc:
        print(f"configuration error: {exc}", file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            code = getattr(node, "exit_code", code) or code
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def speed_profile_msg(header, episode_id: int, tick: int, planner: str, plan) -> "SpeedProfile":
    """A SpeedProfile message from any plan object with t, s, v, a, j arrays, feasible, reason, cost, jerk_command."""
    from merge_interfaces.msg import SpeedProfile
    msg = SpeedProfile(episode_id=int(episode_id), tick=int(tick), planner=planner, feasible=bool(plan.feasible),
                       reason=str(plan.reason), cost=float(plan.cost), jerk_command=float(plan.jerk_command))
    msg.header = header
    msg.t, msg.s, msg.v, msg.a, msg.j = ([float(x) for x in arr] for arr in (plan.t, plan.s, plan.v, plan.a, plan.j))
    return msg


def all_params(node: Node) -> dict:
    """Every parameter given to a node (automatically_declare_parameters_from_overrides=True), minus rclpy's own."""
    return {name: p.value for name, p in node.get_parameters_by_prefix("").items() if name not in ROS_BUILTIN_PARAMS}
