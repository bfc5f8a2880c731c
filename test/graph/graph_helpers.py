"""Start node processes of the merge graph and talk to them from the test process."""
from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import rclpy
from merge_launch.processes import die_with_launcher

ROOT = Path(__file__).resolve().parents[2]


def node_exe(package: str, executable: str) -> str:
    """The installed executable, as ros2 run finds it (the ament index)."""
    from ament_index_python.packages import get_package_prefix
    exe = Path(get_package_prefix(package)) / "lib" / package / executable
    assert exe.exists(), f"{exe} not built: run scripts/setup.sh"
    return str(exe)



def start_node(package: str, executable: str, params: dict | None = None, params_file: str | None = None,
               log_name: str | None = None, ros_args: list[str] | None = None) -> subprocess.Popen:
    cmd = [node_exe(package, executable), "--ros-args", *(ros_args or [])]
    if params_file:   # package://PKG/PATH (the installed file) or a path
        from merge_world.config import resolve_path
        cmd += ["--params-file", str(resolve_path(params_file))]
    for k, v in (params or {}).items():
        v = str(v).lower() if isinstance(v, bool) else v
        cmd += ["-p", f"{k}:={v}"]
    log_dir = ROOT / "log" / "test"
    log_dir.mkdir(parents=True, exist_ok=True)
    out = open(log_dir / f"{log_name or executable}.log", "w")
    # a node dies with the test process, however that ends (a killed run leaves no node behind on the graph)
    return subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=os.environ.copy(),
                            preexec_fn=die_with_launcher)


def stop(proc: subprocess.Popen, timeout: float = 5.0) -> int:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


def spin_until(node, predicate, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        rclpy.spin_once(node, timeout_sec=0.02)
    return predicate()


def call_service(node, client, request, timeout: float = 10.0):
    assert client.wait_for_service(timeout_sec=timeout), f"service {client.srv_name} not available"
    fut = client.call_async(request)
    assert spin_until(node, fut.done, timeout), f"service {client.srv_name} did not answer"
    return fut.result()


def publish_route(node):
    """Publish the ego's route (latched) as the bridge does: the policy and the supervisor subscribe to the world
    state only once they have it. Keep the returned publisher alive while the nodes run."""
    from merge_interfaces.msg import EgoRoute
    from merge_world.ros_io import ROUTE_QOS, route_to_msg
    from sumo_bridge.geometry import route_geometry
    from sumo_bridge.network import build_network
    from sumo_bridge.scenario import load_scenario
    route = route_geometry(build_network(), load_scenario())
    pub = node.create_publisher(EgoRoute, "/merge/route", ROUTE_QOS)
    pub.publish(route_to_msg(route.path, route.merge_s, route.goal_s))
    return pub
