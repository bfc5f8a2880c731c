"""A minimal client of the Foxglove WebSocket protocol (foxglove.sdk.v1): what a server advertises, subscriptions,
messages. The live view's test and benchmark client; also a command that checks a live view serves:

    python -m merge_live_view.client [--port 8765] [--topics T,T | all] [--seconds 10]

subscribes the topics (default: every advertised channel), and prints how many messages each delivered; exit code 1
when nothing arrived, 2 when no server answers.
"""
from __future__ import annotations

import argparse
import json
import signal
import socket
import struct
import sys
import time

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA = 0x01   # binary opcode: u8 op, u32 subscription id, u64 log time (ns), payload


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now (for a live view started next: a test's or a benchmark's)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class FoxgloveClient:
    """A minimal client of the Foxglove WebSocket protocol: channels advertised, subscribe, take messages."""

    def __init__(self, port: int, subscribe_all: bool = False):
        self.port = port
        self.subscribe_all = subscribe_all   # subscribe every channel as it is advertised
        self.channels: dict[int, dict] = {}      # id -> advertised channel
        self.server_info: dict = {}
        self.subscriptions: dict[int, dict] = {}  # subscription id -> channel
        self.next_id = 1
        self.closed: str | None = None              # why the server closed the connection, once it has

    def pump(self, timeout: float):
        """The next message: a control message (dict, advertisements recorded), (channel, payload) of a message, or
        None for another binary message (time, service responses). TimeoutError when none came in ``timeout`` s."""
        m = self.ws.recv(timeout=timeout)
        if isinstance(m, str):
            j = json.loads(m)
            if j["op"] == "serverInfo":
                self.server_info = j
            elif j["op"] == "advertise":
                self.channels.update({c["id"]: c for c in j["channels"]})
                if self.subscribe_all:
                    self.subscribe(*(c["topic"] for c in j["channels"]))
            elif j["op"] == "unadvertise":
                for cid in j["channelIds"]:
                    self.channels.pop(cid, None)
            return j
        if m[0] != MESSAGE_DATA:
            return None
        sub = struct.unpack_from("<I", m, 1)[0]
        return self.subscriptions[sub], m[13:]

    def channel(self, topic: str, timeout: float = 20.0) -> dict:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            found = [c for c in self.channels.values() if c["topic"] == topic]
            if found:
                return found[0]
            try:
                self.pump(0.5)
            except TimeoutError:
                pass
        raise TimeoutError(f"{topic} not advertised within {timeout} s (advertised: "
                             f"{sorted(c['topic'] for c in self.channels.values())})")

    def subscribe(self, *topics: str) -> None:
        subs = []
        for t in topics:
            c = self.channel(t)
            self.subscriptions[self.next_id] = c
            subs.append({"id": self.next_id, "channelId": c["id"]})
            self.next_id += 1
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def take(self, counts: dict[str, int], timeout: float) -> dict[str, list[bytes]]:
        """Payloads per topic until each topic of ``counts`` has that many (or the timeout, or the server closed the
        connection: ``closed`` then says why)."""
        got: dict[str, list[bytes]] = {t: [] for t in counts}
        end = time.monotonic() + timeout
        while time.monotonic() < end and any(len(got[t]) < n for t, n in counts.items()):
            try:
                m = self.pump(max(0.05, end - time.monotonic()))
            except TimeoutError:
                break
            except ConnectionClosed as exc:
                self.closed = str(exc)
                break
            if isinstance(m, tuple) and m[0]["topic"] in got:
                got[m[0]["topic"]].append(m[1])
        return got

    def __enter__(self) -> "FoxgloveClient":
        self.connection = connect(f"ws://127.0.0.1:{self.port}", subprotocols=[SUBPROTOCOL], max_size=None,
                                  open_timeout=10)
        self.ws = self.connection.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self.connection.__exit__(*exc)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--port", type=int, default=8765)
    ap.add_argument("--topics", default="all", help="comma-separated topics, or all (every advertised channel)")
    ap.add_argument("--seconds", type=float, default=10.0, help="how long to watch")
    ap.add_argument("--connect-timeout", type=float, default=60.0, help="s to wait for the server")
    a = ap.parse_args(argv)
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    end = time.monotonic() + a.connect_timeout
    while True:
        try:
            client = FoxgloveClient(a.port, subscribe_all=a.topics == "all").__enter__()
            break
        except OSError as exc:
            if time.monotonic() > end:
                print(f"merge_live_view.client: no server on 127.0.0.1:{a.port}: {exc}", file=sys.stderr)
                return 2
            time.sleep(0.2)
    try:
        topics = [] if a.topics == "all" else a.topics.split(",")
        if topics:
            client.subscribe(*topics)
        counts = {t: 0 for t in topics}
        end = time.monotonic() + a.seconds
        try:
            while time.monotonic() < end:
                try:
                    m = client.pump(max(0.05, end - time.monotonic()))
                except TimeoutError:
                    continue
                if isinstance(m, tuple):
                    counts[m[0]["topic"]] = counts.get(m[0]["topic"], 0) + 1
        except (KeyboardInterrupt, ConnectionClosed):   # SIGINT / SIGTERM, or the server went: the counts so far
            pass
    finally:
        client.__exit__(None, None, None)
    print(json.dumps(counts), flush=True)
    return 0 if any(counts.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
