"""The live view (merge_run --live-view): a Foxglove WebSocket client on 127.0.0.1 sees the running graph, decodes
its world states and decisions from the advertised ros2msg schemas with mcap-ros2-support's decoder and the scene
from its protobuf schema, keeps receiving after it disconnects and reconnects, and nothing listens on a
non-loopback address."""
from __future__ import annotations

import base64
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap_ros2.decoder import DecoderFactory

from merge_live_view.client import FoxgloveClient, free_port

pytestmark = pytest.mark.graph
ROOT = Path(__file__).resolve().parents[2]


class Schema:   # what mcap_ros2's DecoderFactory reads of an MCAP schema record
    def __init__(self, name: str, encoding: str, data: bytes):
        self.id, self.name, self.encoding, self.data = 1, name, encoding, data


def ros2_decoder(channel: dict):
    assert channel["encoding"] == "cdr" and channel["schemaEncoding"] == "ros2msg", channel
    return DecoderFactory().decoder_for("cdr", Schema(channel["schemaName"], "ros2msg", channel["schema"].encode()))


def protobuf_class(channel: dict):
    """The message class of a protobuf channel from its advertised FileDescriptorSet (base64)."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    assert channel["encoding"] == "protobuf" and channel["schemaEncoding"] == "protobuf", channel
    fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"]))


def listeners(port: int) -> list[str]:
    """Local addresses in LISTEN state on ``port`` (IPv4 and IPv6), from /proc/net."""
    out = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            addr, p = local.split(":")
            if state == "0A" and int(p, 16) == port:
                out.append(addr)
    return out


def wait_for_listener(port: int, proc, timeout: float = 60.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        assert proc.poll() is None, "merge_run ended before the live view listened"
        if listeners(port):
            return
        time.sleep(0.1)
    raise AssertionError(f"nothing listens on port {port} after {timeout} s")


@pytest.fixture(scope="module")
def live_run(tmp_path_factory):
    port = free_port()
    log = tmp_path_factory.mktemp("live") / "merge_run.txt"
    with open(log, "w") as out:   # more episodes than the test watches: the run cannot end while it does
        proc = subprocess.Popen([sys.executable, "-m", "merge_launch.run", "--live-view", str(port), "--episodes",
                                 "500", "--no-record"], stdout=out, stderr=subprocess.STDOUT, cwd=ROOT,
                                env=os.environ.copy())
    try:
        wait_for_listener(port, proc)
        yield port, proc, log
    finally:
        if proc.poll() is None:
            proc.terminate()
        proc.wait(timeout=60)


def test_a_client_decodes_world_states_decisions_and_the_scene_and_keeps_receiving_after_a_reconnect(live_run):
    port, proc, log = live_run
    assert listeners(port) == ["0100007F"], \
        f"the live view must listen on 127.0.0.1 only by default, listens on {listeners(port)}"

    wanted = {"/merge/world_state": 30, "/merge/decision": 30, "/live_view/scene": 3}
    tries = []
    for _ in range(2):   # a second connection when the first got too few (once in ~5 fresh-clone runs: no world state)
        with FoxgloveClient(port) as client:
            world_ch, decision_ch = client.channel("/merge/world_state"), client.channel("/merge/decision")
            scene_ch = client.channel("/live_view/scene")
            client.subscribe(*wanted)
            got = client.take(wanted, timeout=30)
        tries.append({t: len(v) for t, v in got.items() if len(v) < wanted[t]})
        if not tries[-1]:
            break
    assert not tries[-1], (f"too few messages before the disconnect, per connection: {tries} (wanted {wanted}; "
                           f"server closed: {client.closed}); merge_run printed:\n{log.read_text()[-3000:]}")
    world = ros2_decoder(world_ch)
    states = [world(p) for p in got["/merge/world_state"]]
    assert all(s.ego.id == "ego" and s.dt > 0 and s.merge_s > 0 for s in states)
    first = max((s.episode_id, s.tick) for s in states)
    decisions = [ros2_decoder(decision_ch)(p) for p in got["/merge/decision"]]
    assert all(d.controller in ("rl", "st", "fallback") and d.rule for d in decisions), \
        [(d.controller, d.rule) for d in decisions]
    scene = protobuf_class(scene_ch).FromString(got["/live_view/scene"][-1])
    ids = {e.id for e in scene.entities}
    assert {"route", "ego"} <= ids, ids
    assert next(e for e in scene.entities if e.id == "ego").cubes, "the ego has no cube"

    with FoxgloveClient(port) as again:   # a new connection, mid-run: the same channels, the graph moved on
        again.subscribe("/merge/world_state", "/merge/decision", "/merge/route")
        later = again.take({"/merge/world_state": 20, "/merge/decision": 20, "/merge/route": 1}, timeout=30)
        with FoxgloveClient(port) as third:   # the latched route reaches a client that comes while it is watched
            third.subscribe("/merge/route")
            route = third.take({"/merge/route": 1}, timeout=10)["/merge/route"]
    assert later["/merge/route"] and route, "a client subscribed to the latched route did not get it"
    assert ros2_decoder(third.channel("/merge/route"))(route[0]).merge_s > 0
    assert len(later["/merge/world_state"]) >= 20 and len(later["/merge/decision"]) >= 20, \
        {t: len(v) for t, v in later.items()}
    newest = max((s.episode_id, s.tick) for s in map(world, later["/merge/world_state"]))
    assert newest > first, f"after the reconnect the newest world state {newest} is not past {first}"

    assert proc.poll() is None, f"the run ended while watched:\n{log.read_text()[-3000:]}"
    proc.send_signal(signal.SIGINT)   # Ctrl-C: the graph, the live view with it, stops cleanly
    assert proc.wait(timeout=60) == 130, log.read_text()[-3000:]
    assert "interrupted: stopping the graph" in log.read_text()


def test_a_bad_address_is_a_usage_error():
    proc = subprocess.run([sys.executable, "-m", "merge_launch.run", "--live-view", "localhost:http", "--no-record"],
                          capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert proc.returncode == 2 and "expected [HOST:]PORT" in proc.stderr, proc.stderr


def test_a_taken_port_is_a_usage_error_before_the_graph_starts():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        proc = subprocess.run([sys.executable, "-m", "merge_launch.run", "--live-view", str(port), "--no-record",
                               "--episodes", "1"], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert f"--live-view 127.0.0.1:{port}: cannot listen there" in proc.stderr and "graph:" not in proc.stdout


@pytest.mark.slow   # the quick suite's fault cases hold a lost node that the run outlives (policy_lost)
def test_the_live_view_dying_does_not_stop_the_run(tmp_path):
    port = free_port()
    with open(tmp_path / "run.txt", "w") as out:
        proc = subprocess.Popen([sys.executable, "-m", "merge_launch.run", "--live-view", str(port), "--episodes",
                                 "4", "--no-record"], stdout=out, stderr=subprocess.STDOUT, cwd=ROOT,
                                env=os.environ.copy())
    try:
        wait_for_listener(port, proc)
        pids = subprocess.run(["pgrep", "-f", f"live_view_node.*port:={port}"], capture_output=True,
                              text=True).stdout.split()
        assert len(pids) == 1, pids
        os.kill(int(pids[0]), 9)
        assert proc.wait(timeout=120) == 0, (tmp_path / "run.txt").read_text()[-3000:]
    finally:
        if proc.poll() is None:
            proc.kill()
    text = (tmp_path / "run.txt").read_text()
    assert "live view: live_view exited early with code -9" in text and "4 episodes" in text, text[-3000:]
