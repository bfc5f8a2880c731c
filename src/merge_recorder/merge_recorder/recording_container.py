"""recording_container: one node of the graph and the recorder in one process, as rosbag2's composable recorder.

The recorder's readers then share the host node's DDS participant: what the host already receives reaches them in
the same shared-memory delivery, what the host publishes is handed over inside the process, and the separate
recorder process, woken once per message, is gone (scripts/bench_recording.py --record-in measures it).

    recording_container merge_supervisor.node:MergeSupervisor output:=run.mcap seed:=3 --ros-args <the host's>

Before --ros-args: the host node's class (module:Class) and the recorder's parameters (name:=value); the ROS
arguments after it are the host's (params file, overrides, remaps) and do not reach the recorder. SIGINT/SIGTERM:
the host stops, the recorder takes what is queued and closes the file. Exit code: the host's (2 on a configuration
error of either node).
"""
from __future__ import annotations

import importlib
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions

from merge_world.config import ConfigError
from merge_world.ros_io import make_executor, stop_on_signals

from .recorder_node import CLOSE_GRACE_S, Recorder

USAGE = "usage: recording_container MODULE:CLASS [NAME:=VALUE ...] [--ros-args ...]"


def parse(argv: list[str]) -> tuple[str, list[str]]:
    """(host class spec, recorder parameter assignments) from the arguments before --ros-args."""
    # split by hand: rclpy's remove_ros_args has rcl parse the recorder's name:=value too, and warn about them
    own = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    if not own or ":=" in own[0] or own[0].count(":") != 1:
        raise ConfigError(f"the first argument must be the host node's MODULE:CLASS; {USAGE}")
    bad = [a for a in own[1:] if ":=" not in a]
    if bad:
        raise ConfigError(f"recorder parameters must be NAME:=VALUE, got {', '.join(bad)}; {USAGE}")
    return own[0], own[1:]


def load_node_class(spec: str):
    module, _, name = spec.partition(":")
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as exc:
        raise ConfigError(f"cannot load the host node {spec}: {type(exc).__name__}: {exc}") from exc


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv if argv is None else argv)
    try:
        host_spec, recorder_params = parse(argv)
    except ConfigError as exc:
        print(f"configuration error: {exc}", file=sys.stderr)
        return 2
    # only the ROS arguments: rcl would read the recorder's name:=value as (deprecated) remapping rules
    ros_args = argv[argv.index("--ros-args"):] if "--ros-args" in argv else []
    rclpy.init(args=[argv[0], *ros_args], signal_handler_options=SignalHandlerOptions.NO)
    signals = stop_on_signals(grace_s=CLOSE_GRACE_S)
    host = recorder = None
    code = 0
    try:
        host_class = load_node_class(host_spec)
        executor = make_executor()
        # the recorder first, so that it subscribes its listed topics before the host publishes
        recorder = Recorder(cli_args=["--ros-args", *[a for p in recorder_params for a in ("-p", p)]],
                            use_global_arguments=False)
        executor.add_node(recorder)
        host = host_class()
        executor.add_node(host)
        while rclpy.ok() and not signals["stop"] and not getattr(host, "finished", False):
            executor.spin_once(timeout_sec=0.1)
        recorder.drain()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ConfigError as exc:
        print(f"configuration error: {exc}", file=sys.stderr)
        code = 2
    finally:
        if host is not None:
            code = getattr(host, "exit_code", code) or code
            host.destroy_node()
        if recorder is not None and not recorder.close_and_destroy():
            code = code or 1
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    raise SystemExit(main())
