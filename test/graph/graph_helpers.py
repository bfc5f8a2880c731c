"""Start node processes of the merge graph and talk to them from the test process."""
from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import rclpy

ROOT = Path(__file__).resolve().parents[2]


def node_exe(package: str, executable: str) -> str:
    exe = ROOT / "install" / package / "lib" / package / executable
    assert exe.exists(), f"{exe} not built: run scripts/setup.sh"
    return str(exe)


def start_node(package: str, executable: str, params: dict | None = None, params_file: str | None = None,
               log_name: str | None = None, ros_args: list[str] | None = None) -> subprocess.Popen:
    cmd = [node_exe(package, executable), "--ros-args", *(ros_args or [])]
    if params_file:
        cmd += ["--params-file", str(ROOT / params_file)]
    for k, v in (params or {}).items():
        v = str(v).lower() if isinstance(v, bool) else v
        cmd += ["-p", f"{k}:={v}"]
    log_dir = ROOT / "log" / "test"
    log_dir.mkdir(parents=True, exist_ok=True)
    out = open(log_dir / f"{log_name or executable}.log", "w")
    return subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=os.environ.copy())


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
