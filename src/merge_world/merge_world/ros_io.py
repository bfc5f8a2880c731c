"""The ROS side of the world model: message <-> snapshot and route conversion, declared and validated node
parameters, the start-up gates, the executor and a node main().

Only nodes import this module; the cores stay ROS-free.
"""
from __future__ import annotations

import dataclasses
import math
import os
import signal
import sys
import time
import typing
from typing import Callable, TypeVar

import numpy as np
import rclpy
import rclpy.executors
from builtin_interfaces.msg import Time
from merge_interfaces.msg import EgoRoute
from merge_interfaces.msg import VehicleState as VehicleStateMsg
from merge_interfaces.msg import WorldState
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from .config import ConfigError, from_dict, param  # noqa: F401 - param: the nodes import it from here too
from .world import EgoPath, VehicleState, WorldSnapshot, validate_snapshot

T = TypeVar("T")
ROS_BUILTIN_PARAMS = {"use_sim_time", "start_type_description_service"}  # every rclpy node declares these


def to_time(t: float) -> Time:
    """A stamp from seconds, to the nearest nanosecond; a fraction that rounds up to a whole second carries into
    sec (a sum of 0.2 s ticks lands just below whole seconds: 94.99999999999 s is 95 s, not 94)."""
    sec, nanosec = divmod(round(t * 1e9), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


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
    msg.conflict_s = float(snap.conflict_s)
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
                         sensor_range=msg.sensor_range, path=path, conflict_s=msg.conflict_s)
    validate_snapshot(snap)
    return snap


def vehicle_model_file_param() -> dataclasses.Field:
    """The ``vehicle_model_file`` parameter every node that moves or predicts the ego declares."""
    return param("", "the shared vehicle model (the ego's limits, f-hat); empty: "
                     "package://merge_world/config/vehicle_model.yaml")


_PARAM_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
                float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}
_ARRAY_TYPES = {bool: ParameterType.PARAMETER_BOOL_ARRAY, int: ParameterType.PARAMETER_INTEGER_ARRAY,
                float: ParameterType.PARAMETER_DOUBLE_ARRAY, str: ParameterType.PARAMETER_STRING_ARRAY}
_UNSET_ARRAY = {ParameterType.PARAMETER_STRING_ARRAY: Parameter.Type.STRING_ARRAY,
                ParameterType.PARAMETER_DOUBLE_ARRAY: Parameter.Type.DOUBLE_ARRAY,
                ParameterType.PARAMETER_INTEGER_ARRAY: Parameter.Type.INTEGER_ARRAY,
                ParameterType.PARAMETER_BOOL_ARRAY: Parameter.Type.BOOL_ARRAY}


def _param_type(tp) -> int | None:
    """The ROS parameter type of a dataclass field's annotation; None for what is not a parameter (nested)."""
    if tp in _PARAM_TYPES:
        return _PARAM_TYPES[tp]
    if tp in (list, tuple):
        return ParameterType.PARAMETER_STRING_ARRAY
    if typing.get_origin(tp) in (list, tuple):
        (item, *_) = typing.get_args(tp) or (str,)
        return _ARRAY_TYPES.get(item)
    return None


def parameter_fields(cls) -> list[dataclasses.Field]:
    """The fields of ``cls`` that are ROS parameters (scalars and arrays; nested dataclasses are not)."""
    hints = typing.get_type_hints(cls)
    return [f for f in dataclasses.fields(cls) if f.init and _param_type(hints[f.name]) is not None]


def declare_params(node: Node, cls: type[T], where: str | None = None, fixed: dict | None = None) -> T:
    """Declare the fields of dataclass ``cls`` as the node's parameters and return them validated.

    The values given to the node (its parameter file, ``-p`` overrides) are read and validated by ``from_dict``
    (types, ranges, ``__post_init__`` checks; an error names the key); then each field is declared read-only with
    a descriptor (type, description, range) and the validated value, so ``ros2 param get/describe`` show what the
    node runs with. Parameters are read once at start-up: none of them may change while the node runs.
    ``fixed``: values of fields that are not parameters (nested dataclasses such as the vehicle model)."""
    where = where or node.get_name()
    fields = parameter_fields(cls)
    given = {f.name: node._parameter_overrides[f.name].value for f in fields if f.name in node._parameter_overrides}
    value = from_dict(cls, {**given, **(fixed or {})}, where)
    hints = typing.get_type_hints(cls)
    for f in fields:
        ptype = _param_type(hints[f.name])
        v = getattr(value, f.name)
        v = list(v) if isinstance(v, tuple) else v
        if isinstance(v, list) and v and ptype == ParameterType.PARAMETER_STRING_ARRAY and not isinstance(v[0], str):
            ptype = _ARRAY_TYPES.get(type(v[0]), ptype)
        desc = ParameterDescriptor(name=f.name, type=ptype, read_only=True,
                                   description=f.metadata.get("description") or f"{cls.__name__}.{f.name}")
        rng = f.metadata.get("range")
        if rng is not None and ptype == ParameterType.PARAMETER_DOUBLE:
            desc.floating_point_range = [FloatingPointRange(from_value=float(rng[0]), to_value=float(rng[1]))]
        elif rng is not None and ptype == ParameterType.PARAMETER_INTEGER:
            desc.integer_range = [IntegerRange(from_value=int(rng[0]), to_value=int(rng[1]), step=1)]
        try:
            node.declare_parameter(f.name, _UNSET_ARRAY.get(ptype) if v == [] else v, desc, ignore_override=True)
        except Exception as exc:   # rclpy's InvalidParameter*Exception: a value outside the declared range
            raise ConfigError(f"{where}.{f.name}: {exc}") from exc
    return value


def reject_unknown_params(node: Node) -> None:
    """Stop start-up when the node was given a parameter it does not declare (a typo would otherwise be ignored).
    rclpy's ``qos_overrides.*`` are refused too, with what to do instead: no publisher or subscription of these nodes
    takes overrides, so one would be ignored in silence (their QoS is docs/interface.md's)."""
    declared = set(node._parameters)
    given = set(node._parameter_overrides) - declared - ROS_BUILTIN_PARAMS
    qos = sorted(k for k in given if k.startswith("qos_overrides."))
    if qos:
        raise ConfigError(f"{node.get_name()}: QoS overrides are not taken ({', '.join(qos)}): the topics' QoS is "
                          f"fixed (docs/interface.md); the plan and command durabilities are parameters")
    unknown = sorted(given)
    if unknown:
        raise ConfigError(f"{node.get_name()}: unknown parameter(s) {', '.join(unknown)}; known: "
                          f"{', '.join(sorted(declared - ROS_BUILTIN_PARAMS))}")


def load_params(node: Node, cls: type[T], fixed: dict | None = None) -> T:
    """declare_params for a node whose parameters are the fields of one dataclass, then reject_unknown_params."""
    value = declare_params(node, cls, fixed=fixed)
    reject_unknown_params(node)
    return value


# ------------------------------------------------------------------ the route (EgoRoute, latched)
ROUTE_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def route_to_msg(path: EgoPath, merge_s: float, goal_s: float, frame_id: str = "map") -> EgoRoute:
    msg = EgoRoute(merge_s=float(merge_s), goal_s=float(goal_s))
    msg.header.frame_id = frame_id
    msg.s, msg.x, msg.y = ([float(v) for v in arr] for arr in (path.s_points, path.x_points, path.y_points))
    return msg


def path_from_route(msg: EgoRoute) -> EgoPath:
    """The route's path polyline, validated (raises ValueError naming the field: lengths, NaN, s not increasing)."""
    import numpy as np
    if not (len(msg.s) == len(msg.x) == len(msg.y)):
        raise ValueError(f"route: s, x, y have {len(msg.s)}, {len(msg.x)}, {len(msg.y)} points; they must agree")
    if not (math.isfinite(msg.merge_s) and math.isfinite(msg.goal_s) and msg.merge_s < msg.goal_s):
        raise ValueError(f"route: need finite merge_s < goal_s, got {msg.merge_s!r}, {msg.goal_s!r}")
    path = EgoPath(np.array(msg.s, dtype=np.float64), np.array(msg.x, dtype=np.float64),
                   np.array(msg.y, dtype=np.float64))
    # beyond its ends np.interp holds the end point: a rollout past them would see the ego stand still
    if len(msg.s) < 2 or msg.s[0] > 0.0 or msg.s[-1] < msg.goal_s:
        raise ValueError(f"route: the polyline must cover s from 0 to goal_s ({msg.goal_s!r} m) with 2 points at "
                         f"least; it has {len(msg.s)} from {msg.s[0] if len(msg.s) else None!r} to "
                         f"{msg.s[-1] if len(msg.s) else None!r}")
    from .guard import LIMITS
    if max(abs(v) for v in (*msg.x, *msg.y, msg.goal_s)) > LIMITS.max_coordinate:
        raise ValueError(f"route: coordinates beyond the world states' limit ({LIMITS.max_coordinate:g} m)")
    return path


class RouteInput:
    """The newest valid route on ``topic`` (transient local: a node started late still gets it). ``path`` is None
    until one has arrived; an invalid route is logged and ignored, the previous one stays."""

    def __init__(self, node: Node, topic: str) -> None:
        self.node = node
        self.path: EgoPath | None = None
        self.merge_s = self.goal_s = math.nan
        self.sub = node.create_subscription(EgoRoute, topic, self.on_route, ROUTE_QOS)

    def on_route(self, msg: EgoRoute) -> None:
        try:
            path = path_from_route(msg)
        except ValueError as exc:
            self.node.get_logger().error(f"ignoring route: {exc}")
            return
        if self.path is None:
            self.node.get_logger().info(f"route: {len(path.s_points)} points, merge at s={msg.merge_s:.2f} m")
        elif not (all(np.array_equal(getattr(path, f), getattr(self.path, f))
                      for f in ("s_points", "x_points", "y_points"))
                  and (msg.merge_s, msg.goal_s) == (self.merge_s, self.goal_s)):
            # a new scenario's route, or another writer's: either way what every later tick is planned on changes
            self.node.get_logger().warning(f"route replaced: {len(path.s_points)} points, merge at "
                                           f"s={msg.merge_s:.2f} m, goal at s={msg.goal_s:.2f} m")
        self.path, self.merge_s, self.goal_s = path, msg.merge_s, msg.goal_s

    def problem(self, world) -> str | None:
        """Why a world state does not belong to this route (its merge point or goal differ), or None."""
        if abs(world.merge_s - self.merge_s) > 1e-6 or abs(world.goal_s - self.goal_s) > 1e-6:
            return (f"route_mismatch: the world state's merge_s/goal_s {world.merge_s:.3f}/{world.goal_s:.3f} m "
                    f"are not the route's {self.merge_s:.3f}/{self.goal_s:.3f} m")
        return None


INPUT_DEPTH = 100   # messages an input's history holds
ANSWER_DEPTH = 10   # answers a publisher keeps for a reader matched late
DURABILITIES = ("transient_local", "volatile")


def input_qos(transient_local: bool = False) -> QoSProfile:
    """The QoS of an input a node acts on (the world state, the plans, the commands): reliable, and a history deep
    enough that a burst from another writer (a keyless topic's one history is shared by every writer) cannot push the
    input out before it is taken; a repeat is dropped unread (WorldInput), so the depth costs microseconds a message.
    (test/faults/test_adversary.py: with 10 on the plan inputs, a real plan was lost in 4 of 8 runs; with 100, in none
    of 8.) ``transient_local``: also the answers published before the two ends matched. Discovery is not symmetric: a
    writer can see its first reader (a recorder, a checker) and publish tick 0 before it sees the reader that needs
    it; a volatile reader matched a moment later never gets that tick."""
    return QoSProfile(depth=INPUT_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if transient_local else DurabilityPolicy.VOLATILE)


def answer_qos() -> QoSProfile:
    """The QoS of an answer to a tick (a plan, a command, a decision): reliable and transient local with the last
    ANSWER_DEPTH answers, so a reader that matches late still gets the answer to the tick it waits for (input_qos).
    It serves volatile readers too (a publisher's transient local satisfies a reader's volatile)."""
    return QoSProfile(depth=ANSWER_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def durability_param(what: str) -> dataclasses.Field:
    """A node's ``*_durability`` parameter: what durability its input ``what`` requests of the writers."""
    return param("transient_local", f"{what}: transient_local (the writers must offer it, as the answer QoS of "
                                    f"merge_world does: an answer published before the match is not lost) or "
                                    f"volatile (for writers that offer only that; tick 0 can then be lost)")


def observer_qos(node: Node, topic: str, depth: int, best_effort: bool, latched: bool = False) -> QoSProfile:
    """The QoS of an observer of any topic (the recorder, the live view) that matches the topic's publishers:
    transient local where every publisher offers it (or, with no publisher yet, where ``latched`` says the topic is),
    best effort where a publisher is, or everywhere but on latched topics with ``best_effort`` (a best-effort reader
    never acknowledges a sample, so it costs the publishers no ACKNACK wake-ups); else reliable (rosbag2's rule)."""
    qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
    try:
        infos = node.get_publishers_info_by_topic(topic)
    except Exception:  # noqa: BLE001 - a topic that went away meanwhile: the defaults
        infos = []
    if latched and not infos:
        qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
    if infos:
        if any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos):
            qos.reliability = ReliabilityPolicy.BEST_EFFORT
        if all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos):
            qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
    if best_effort and qos.durability != DurabilityPolicy.TRANSIENT_LOCAL:
        qos.reliability = ReliabilityPolicy.BEST_EFFORT
    return qos


def answer_input(node: Node, msg_type, topic: str, callback, durability: str, parameter: str, **kwargs):
    """A subscription to answers (plans, commands) with input_qos(durability); a writer whose QoS cannot match it
    is named in the log with the parameter that would let it in (rclpy's own warning does not say what to do)."""
    from rclpy.event_handler import SubscriptionEventCallbacks

    def incompatible(info) -> None:
        node.get_logger().error(
            f"a writer of {topic} offers a QoS this reader cannot match (policy {info.last_policy_kind}); its "
            f"messages are not received: publish with merge_world.ros_io.answer_qos() (reliable, transient local) "
            f"or give {node.get_name()} the parameter {parameter}:=volatile", throttle_duration_sec=5.0)
    return node.create_subscription(msg_type, topic, callback, input_qos(durability == "transient_local"),
                                    event_callbacks=SubscriptionEventCallbacks(incompatible_qos=incompatible),
                                    **kwargs)


WAIT_WARNING_S = 60.0   # s waited for a node's inputs and readers after which the wait is logged as a warning


def subscribe_when_connected(node: Node, missing: Callable[[], list[str]], msg_type, topic: str, callback,
                             qos, *, health: "HealthReport | None" = None, **kwargs) -> None:
    """Create the subscription that drives ``node`` (its trigger input) once ``missing()`` is empty: the node's outputs
    have readers and its other inputs writers, matched at the DDS level (publisher.get_subscription_count(),
    subscription.get_publisher_count()). A message sent on a link whose two ends have not matched yet is lost, so an
    upstream that waits for the readers of its topic before it publishes (the bridge's min_subscribers, the fault
    relay) so waits for the whole chain behind each of them. ``missing()`` names what is not there yet (the log says
    it, with the topic names as remapped), and so does ``health`` (the node's HealthReport) on /diagnostics. The wait
    runs on the steady clock: the node's clock may be /clock (use_sim_time), which the bridge starts only once its
    readers are there."""
    started = time.monotonic()
    timer = None
    resolved = node.resolve_topic_name(topic)
    if health is not None:   # until the first poll says what exactly
        health.waiting = (f"its inputs and readers before subscribing to {resolved}", started)

    def poll() -> None:
        what = missing()
        if what:
            waited, what = time.monotonic() - started, ", ".join(what)
            if health is not None:
                health.waiting = (f"{what} before subscribing to {resolved}", started)
            if waited < WAIT_WARNING_S:
                node.get_logger().info(f"waiting for {what} before subscribing to {resolved} ({waited:.0f} s)",
                                       throttle_duration_sec=5.0, skip_first=True)
            else:   # a graph connects in seconds (a fresh install's first start compiles for 30-40 s): this long,
                # something the node needs is not there
                node.get_logger().warning(f"still waiting for {what} before subscribing to {resolved} "
                                          f"({waited:.0f} s): this node answers nothing until then",
                                          throttle_duration_sec=10.0)
            return
        timer.cancel()
        node.destroy_timer(timer)
        node.create_subscription(msg_type, topic, callback, qos, **kwargs)
        if health is not None:
            health.waiting = None

    timer = node.create_timer(0.02, poll, clock=steady_clock())


def steady_clock():
    """The clock of a node's own timers that must run whether or not /clock comes (use_sim_time)."""
    from rclpy.clock import Clock, ClockType
    return Clock(clock_type=ClockType.STEADY_TIME)


def subscribe_when_read(node: Node, outputs, msg_type, topic: str, callback, qos, **kwargs) -> None:
    """subscribe_when_connected for a node that answers on any of ``outputs`` (publishers; None entries skipped):
    it subscribes once one of them has a reader."""
    subscribe_when_connected(node, lambda: no_reader(outputs), msg_type, topic, callback, qos, **kwargs)


def no_reader(outputs) -> list[str]:
    """[] when one of ``outputs`` (publishers; None entries skipped) has a reader, else what is missing."""
    pubs = [p for p in outputs if p is not None]
    return [] if any(p.get_subscription_count() > 0 for p in pubs) else \
        [f"a reader of {' or '.join(p.topic_name for p in pubs)}"]


def reader_endpoints(node: Node, topic: str) -> set[bytes]:
    """The endpoints (DDS GIDs) of every reader of ``topic`` that ``node`` has discovered."""
    return {bytes(i.endpoint_gid) for i in node.get_subscriptions_info_by_topic(topic)}


def new_readers(node: Node, topic: str, before: set[bytes]) -> int:
    """Readers of ``topic`` that came up since ``before`` (reader_endpoints), other than ``node``'s own. Told by
    endpoint, not by a count: a count misses a new reader while another one leaves, and counts one that was there."""
    return sum(bytes(i.endpoint_gid) not in before and i.node_name != node.get_name()
               for i in node.get_subscriptions_info_by_topic(topic))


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


SHUTDOWN_GRACE_S = 4.0   # below the launcher's 5 s before SIGKILL (merge_launch.processes), so the stacks get written
BACKSTOP_S = 2           # after the grace: the kernel ends a process that even faulthandler's deadline did not
_STOP_FLAG: dict | None = None   # one installation per process


def stop_on_signals(grace_s: float = SHUTDOWN_GRACE_S) -> dict:
    """SIGINT/SIGTERM set the returned dict's "stop" instead of raising KeyboardInterrupt inside whatever callback
    runs (the EventsExecutor logs that as FATAL): the spin loop ends between callbacks and the node shuts down
    cleanly. Pair with rclpy.init(signal_handler_options=SignalHandlerOptions.NO). Installed once per process.

    The shutdown is bounded: ``grace_s`` after the first SIGINT/SIGTERM, a process that has not ended writes every
    thread's stack to stderr (its log) and exits with status 1; BACKSTOP_S later, should it still run (faulthandler's
    watchdog stops when the interpreter finalizes, where a middleware's teardown can block), the kernel ends it
    with SIGALRM. A node whose launcher died by kill -9 gets SIGTERM
    from the kernel and nothing else, so nobody would kill it later. The deadline is armed from a thread woken by the
    signal's C-level handler (signal.set_wakeup_fd), so it holds while the main thread waits in C code that has
    released the interpreter lock (an executor's wait, a blocked lock) and never gets back to run the Python-level
    handler; faulthandler's watchdog that enforces it needs no lock at all. Where a wakeup fd is set already (an
    embedding application's event loop), it is left alone and the Python-level handler arms the deadline."""
    global _STOP_FLAG
    if _STOP_FLAG is not None:
        return _STOP_FLAG
    import faulthandler
    import threading
    flag = {"stop": False}
    armed = threading.Event()
    stopping = {int(signal.SIGINT), int(signal.SIGTERM)}

    def stop() -> None:
        flag["stop"] = True
        if not armed.is_set():
            armed.set()
            faulthandler.dump_traceback_later(grace_s, exit=True)
            # and the kernel's own deadline, SIGALRM's default action: faulthandler's watchdog ends with the
            # interpreter's finalization, in which a middleware's teardown can still block
            signal.alarm(math.ceil(grace_s) + BACKSTOP_S)

    def on_signal(signum, frame) -> None:
        stop()

    def watch(fd: int) -> None:
        import select
        while not armed.is_set():
            if select.select([fd], [], [])[0] and stopping & set(os.read(fd, 64)):
                stop()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    read_fd, write_fd = os.pipe()
    os.set_blocking(write_fd, False)
    previous = signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)
    if previous != -1:
        signal.set_wakeup_fd(previous)
        os.close(read_fd)
        os.close(write_fd)
    else:
        threading.Thread(target=watch, args=(read_fd,), name="shutdown-deadline", daemon=True).start()
    _STOP_FLAG = flag
    return flag


def guarded(node: Node, callback: Callable, drops=None) -> Callable:
    """``callback`` that never raises out of the executor: an exception is logged (throttled) with the callback's
    name and, with ``drops`` (a merge_world.guard.Drops), counted as "internal_error"; the node keeps running."""
    def wrapped(*args):
        try:
            return callback(*args)
        except Exception as exc:  # noqa: BLE001 - no single message may end a node
            if drops is not None:
                drops.add("internal_error")
            node.get_logger().error(f"{getattr(callback, '__name__', 'callback')}: {type(exc).__name__}: {exc}",
                                    throttle_duration_sec=1.0)
            return None
    wrapped.__name__ = getattr(callback, "__name__", "callback")
    return wrapped


class WorldInput:
    """A node's world-state input through the guard: ``take(data)`` (the raw CDR bytes of a subscription with
    raw=True) returns the WorldState to act on, or None when it was dropped (counted in ``drops`` and logged,
    throttled). A repeated or older tick and an oversized message are dropped before they are deserialized, so a
    flood costs a few microseconds a message; then the schema checks, the route's (when given), and the tick
    sequence."""

    def __init__(self, node: Node, drops, route: "RouteInput | None" = None, what: str = "world state") -> None:
        from .guard import LIMITS, TickSequence
        self.node, self.drops, self.route, self.what = node, drops, route, what
        self.sequence = TickSequence()
        self.stream: dict = {}   # the state of the stream of the world state taken last
        self.max_bytes = LIMITS.max_world_bytes

    def drop(self, key, why: str) -> None:
        self.drops.add(why)
        self.node.get_logger().warning(f"dropped {self.what} episode {key[0]} tick {key[1]}: {why} "
                                       f"(dropped so far: {self.drops.counts})", throttle_duration_sec=1.0)

    def take(self, data: bytes) -> WorldState | None:
        from rclpy.serialization import deserialize_message

        from .guard import world_state_key, world_state_problem
        key = world_state_key(data)
        if key is None:
            self.drop(("?", "?"), "malformed: not a WorldState")
            return None
        if len(data) > self.max_bytes:
            self.sequence.refuse(*key)
            self.drop(key, f"too_many_vehicles: {len(data)} bytes > {self.max_bytes}")
            return None
        why = self.sequence.problem(*key)
        if why is not None:   # not even deserialized: a repeat, or a tick that a later one may confirm
            self.sequence.refuse(*key)
            self.drop(key, why)
            return None
        msg = deserialize_message(data, WorldState)
        problem = world_state_problem(msg) or (self.route.problem(msg) if self.route is not None else None)
        if problem is not None:
            self.sequence.refuse(*key)
            self.drop(key, problem)
            return None
        self.stream = self.sequence.accept(*key)
        return msg

    def follows(self, stream: dict) -> bool:
        """Whether the stream whose state ``stream`` is (``self.stream`` when its tick was taken) is still followed:
        TickSequence lets streams go, a burst of fake ones first, never the established stream before them."""
        return any(s[4] is stream for s in self.sequence.streams.values())

    def stream_state(self, name: str, new: Callable[[], T]) -> T:
        """What the node keeps under ``name`` for the tick stream of the world state take() returned last (created by
        ``new()`` at the stream's first tick; merge_world.guard.TickSequence): the state of one writer's stream is
        never another's."""
        if name not in self.stream:
            self.stream[name] = new()
        return self.stream[name]


class HealthReport:
    """A node's health on /diagnostics (diagnostic_msgs/DiagnosticArray, as ROS nodes report theirs, e.g. for a
    diagnostic aggregator): one status named after the node (its fully qualified name: two nodes of one name in
    different namespaces stay apart), hardware_id "merge_stack", and a value per reason its inputs were dropped,
    nothing else (a merge_world.guard.Drops; running totals, which the bridge puts into each EpisodeResult).

    Sent at most every ``period`` s when the drops changed, and every ``heartbeat`` s in any case, so that a node
    that says nothing is stale, not healthy. Level and message: WARN while the node waits for something before it
    subscribes to its trigger input (``waiting``, which subscribe_when_connected keeps), ERROR once it has waited
    WAIT_WARNING_S (it answers nothing until then), WARN when inputs were dropped since the last report, OK
    otherwise. Both timers run on the steady clock: a node on /clock time still reports while no /clock comes."""

    def __init__(self, node: Node, drops, period: float = 0.1, heartbeat: float = 1.0,
                 topic: str = "/diagnostics") -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        self.node, self.drops, self.sent = node, drops, 0   # the drops total of the last status sent
        self.heartbeat = heartbeat
        self.waiting: tuple[str, float] | None = None   # (what the node waits for, since when: time.monotonic())
        self.pub = node.create_publisher(DiagnosticArray, topic, 10)
        self._last_sent = -math.inf
        node.create_timer(period, self.report, clock=steady_clock())

    def status(self):
        """The node's DiagnosticStatus now (see the class docstring)."""
        from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
        total = self.drops.total
        if self.waiting is not None:
            what, since = self.waiting
            waited = time.monotonic() - since
            level = DiagnosticStatus.ERROR if waited >= WAIT_WARNING_S else DiagnosticStatus.WARN
            message = f"waiting for {what} ({waited:.0f} s): answers nothing until then"
        elif total != self.sent:
            level, message = DiagnosticStatus.WARN, f"{total} inputs dropped ({total - self.sent} new)"
        else:
            level, message = DiagnosticStatus.OK, f"running; {total} inputs dropped"
        return DiagnosticStatus(level=level, name=self.node.get_fully_qualified_name(), hardware_id="merge_stack",
                                message=message,
                                values=[KeyValue(key=k, value=str(n)) for k, n in sorted(self.drops.counts.items())])

    def report(self) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        now = time.monotonic()
        if self.drops.total == self.sent and now - self._last_sent < self.heartbeat:
            return
        msg = DiagnosticArray(status=[self.status()])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(msg)
        self.sent, self._last_sent = self.drops.total, now


class DropTotals:
    """The graph's dropped inputs from the nodes' HealthReports: totals per "node/reason", and what was dropped
    since a mark (an episode's start)."""

    def __init__(self) -> None:
        self.totals: dict[str, int] = {}
        self.marked: dict[str, int] = {}

    def on_diagnostics(self, msg) -> None:
        for status in msg.status:
            if status.hardware_id != "merge_stack":
                continue
            node = status.name.lstrip("/")   # "st_planner", "left/st_planner"
            for kv in status.values:
                try:
                    self.totals[f"{node}/{kv.key}"] = int(kv.value)
                except ValueError:
                    continue

    def mark(self) -> None:
        self.marked = dict(self.totals)

    def since_mark(self) -> dict[str, int]:
        return {k: n - self.marked.get(k, 0) for k, n in sorted(self.totals.items()) if n > self.marked.get(k, 0)}


_CLAIMED_DOMAIN = None   # the lock file held for this process's lifetime


def claim_domain_id(first: int = 20, last: int = 219) -> int:
    """A ROS_DOMAIN_ID no other run on this machine holds: the first id in [first, last] whose lock file
    ($TMPDIR/merge_stack_domain_<id>.lock) this process can lock exclusively. The lock lasts as long as the process,
    and the kernel drops it when the process ends, however it ends, so a crashed run frees its id."""
    global _CLAIMED_DOMAIN
    import fcntl
    import tempfile
    for domain in range(first, last + 1):
        f = open(os.path.join(tempfile.gettempdir(), f"merge_stack_domain_{domain}.lock"), "a")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        _CLAIMED_DOMAIN = f
        return domain
    raise RuntimeError(f"every ROS_DOMAIN_ID in {first}..{last} is held by another run on this machine")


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
