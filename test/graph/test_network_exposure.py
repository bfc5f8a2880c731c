"""Nothing of the graph listens on the network: with the environment of scripts/env.sh (config/fastdds_localhost.xml)
a node's UDP sockets are bound to the loopback address (or are loopback multicast listeners), never to 0.0.0.0 or
a LAN address; and concurrent runs claim different ROS domains."""
from __future__ import annotations

import ipaddress
import subprocess
import sys
import time

import pytest

from graph_helpers import start_node, stop

pytestmark = pytest.mark.graph


def udp_sockets(pid: int) -> list[str]:
    out = subprocess.run(["ss", "-H", "-lunp"], capture_output=True, text=True, timeout=10).stdout
    return [line.split()[3] for line in out.splitlines() if f"pid={pid}," in line]


def test_a_running_node_binds_only_loopback_addresses():
    proc = start_node("st_planner", "st_planner_node", params_file="package://st_planner/config/st_planner.param.yaml",
                      log_name="exposure_st")
    try:
        end, socks = time.monotonic() + 30, []
        while time.monotonic() < end and not socks:
            time.sleep(0.5)
            socks = udp_sockets(proc.pid)
        assert socks, "the node opened no UDP socket (is ss installed?)"
        for local in socks:
            addr = ipaddress.ip_address(local.rsplit(":", 1)[0].strip("[]"))
            assert addr.is_loopback or addr.is_multicast, f"{local}: not loopback ({socks})"
    finally:
        stop(proc)


def test_concurrent_runs_claim_different_domains():
    code = ("from merge_world.ros_io import claim_domain_id; import sys, time; print(claim_domain_id(), flush=True);"
            " sys.stdin.readline()")
    procs = [subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
             for _ in range(3)]
    try:
        ids = [int(p.stdout.readline()) for p in procs]
        assert len(set(ids)) == 3, ids
    finally:
        for p in procs:
            p.communicate("\n", timeout=10)


def test_this_fast_dds_build_has_no_dds_security(tmp_path):
    """Why the graph has no secured mode (docs/hardening.md): the PyPI wheels' Fast DDS is built without DDS
    Security, so rcl refuses any node given an SROS2 keystore. Should a wheel gain it, this fails: then a secured
    graph mode (per-enclave certificates, a participant without them unable to publish) is due."""
    import os
    enclave = tmp_path / "keystore" / "enclaves" / "merge"
    enclave.mkdir(parents=True)
    for f in ("identity_ca.cert.pem", "cert.pem", "key.pem", "permissions_ca.cert.pem", "governance.p7s",
              "permissions.p7s"):
        (enclave / f).write_text("")   # rcl checks that they exist; the RMW refuses before reading them
    env = dict(os.environ, ROS_SECURITY_ENABLE="true", ROS_SECURITY_STRATEGY="Enforce",
               ROS_SECURITY_KEYSTORE=str(tmp_path / "keystore"), ROS_SECURITY_ENCLAVE_OVERRIDE="/merge")
    code = "import rclpy\nrclpy.init()\nrclpy.create_node('secured_probe')\nprint('created')"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert "created" not in out.stdout
    assert "This Fast DDS version doesn't have the security libraries" in out.stderr, out.stderr[-2000:]
