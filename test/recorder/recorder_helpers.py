"""Helpers of the recorder tests: run a short recorded graph, run the recording scripts."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from graph_helpers import ROOT, spin_until, start_node, stop

WORLD = "/merge/world_state"


def run_script(script: str, *args, timeout: float = 60.0) -> subprocess.CompletedProcess:
    """python scripts/<script> args..., in this environment (ROS_DOMAIN_ID included); output captured."""
    return subprocess.run([sys.executable, str(ROOT / "scripts" / script), *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, env=os.environ.copy(), cwd=ROOT)


def start_recorder(node, out: Path, log_name: str = "recorder", **params) -> subprocess.Popen:
    """Start the recorder. Ungated: wait until it subscribes the world state (so it sees tick 0 of what follows).
    Gated (wait_for_graph > 0): it subscribes the world state only once the graph is up, and the bridge (with
    min_subscribers counting it) waits for that.

    The recorder's subscription is told by its endpoint, new since the start (merge_world.ros_io.new_readers). A
    recorder that does not come up is stopped (a leftover
    subscriber of the world state would let later tests' graphs start before their own nodes listen)."""
    from merge_world.ros_io import new_readers, reader_endpoints
    before = reader_endpoints(node, WORLD)
    proc = start_node("merge_recorder", "recorder_node", {"output": str(out), **params}, log_name=log_name)
    if not params.get("wait_for_graph"):
        ok = spin_until(node, lambda: new_readers(node, WORLD, before) > 0 or proc.poll() is not None, 20.0)
        if not ok or proc.poll() is not None:
            stop(proc)
            raise AssertionError(f"recorder did not come up (see log/test/{log_name}.log)")
    return proc


def gentle_planner(node, seen: list[int]):
    """A slow planner that brakes gently, so the episode goes on for a while: answers every world state (its tick
    appended to ``seen``). Returns a function that removes it."""
    from merge_interfaces.msg import JerkCommand, WorldState
    from merge_world.ros_io import answer_qos
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(JerkCommand, "/merge/jerk_command", answer_qos())

    def answer(m: WorldState) -> None:
        seen.append(m.tick)
        time.sleep(0.01)
        pub.publish(JerkCommand(episode_id=m.episode_id, tick=m.tick, jerk=-0.5, source="test"))
    sub = node.create_subscription(WorldState, WORLD, answer, qos)

    def remove() -> None:
        node.destroy_subscription(sub)
        node.destroy_publisher(pub)
    return remove


def start_bridge(traffic: str, seed: int, min_subscribers: int, log_name: str = "rec_bridge", **params):
    p = {"episodes": 1, "traffic_model": traffic, "seed": seed, "min_subscribers": min_subscribers,
         "start_delay": 0.5, **params}
    return start_node("sumo_bridge", "sumo_bridge_node", p, params_file="package://sumo_bridge/config/sumo_bridge.param.yaml",
                      log_name=log_name)


def wait_exit(proc, timeout: float) -> int | None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if proc.poll() is not None:
            return proc.returncode
        time.sleep(0.05)
    return None


def stop_all(*procs) -> list[int]:
    return [stop(p) for p in procs if p is not None]


def clean_shm() -> None:
    """Remove the FastDDS shared-memory segments a kill -9 leaves behind (only unused ones are removed)."""
    exe = Path(os.environ.get("VIRTUAL_ENV", "")) / "bin" / "fastdds"
    if exe.exists():
        subprocess.run([str(exe), "shm", "clean"], capture_output=True, timeout=20)
