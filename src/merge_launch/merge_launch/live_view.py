"""merge_run --live-view: the live_view node (merge_live_view) beside the graph, serving it to Foxglove.

It is an observer, not part of the lockstep loop: the bridge does not wait for it, and it subscribes a topic only
while a Foxglove client watches it (merge_live_view/node.py)."""
from __future__ import annotations

import socket
import sys
from dataclasses import dataclass, field

from merge_world.config import ConfigError

from .launch import Action, Run
from .processes import log_tail

DEFAULT_ADDRESS = "127.0.0.1:8765"


def parse_address(text: str) -> tuple[str, int]:
    """'[HOST:]PORT' -> (host, port); the host defaults to 127.0.0.1 (this machine only)."""
    host, _, port = text.rpartition(":")
    try:
        number = int(port)
    except ValueError:
        raise ValueError(f"--live-view {text!r}: expected [HOST:]PORT, e.g. {DEFAULT_ADDRESS}") from None
    if not 1 <= number <= 65535:   # not 0 either: the launcher prints the address to connect to
        raise ValueError(f"--live-view {text!r}: port {number} is not in 1..65535")
    return (host.strip("[]") or "127.0.0.1"), number


def port_problem(host: str, port: int) -> str | None:
    """Why the live view could not bind host:port now (in use, not an address of this machine), or None. A check
    before the graph starts, so that a taken port is a usage error rather than a node dying mid-run."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)   # as the server binds: TIME_WAIT is no conflict
        try:
            s.bind((host, port))
        except OSError as exc:
            return f"--live-view {host}:{port}: cannot listen there: {exc.strerror or exc}"
    return None


@dataclass
class LiveView(Action):
    host: str
    port: int
    node: str = "live_view"        # its name in the graph description
    names: list[str] = field(default_factory=list)
    observer = True

    def prepare(self, run: Run) -> None:
        problem = port_problem(self.host, self.port)
        if problem:
            raise ConfigError(problem)
        if self.host not in ("127.0.0.1", "::1", "localhost"):
            print(f"live view: serving {self.host}:{self.port}, not only this machine: anyone who reaches the port "
                  f"sees the graph", file=sys.stderr)
        run.processes.start(self.node, run.command(self.node, [f"host:={self.host}", f"port:={self.port}"]))
        self.names.append(self.node)
        print(f"live view: connect Foxglove to ws://{self.host}:{self.port} (layout: "
              f"share/merge_live_view/config/merge.foxglove-layout.json)", flush=True)

    def finish(self, run: Run, results: list[dict]) -> str | None:
        """Stop the node. Its death mid-run is reported, not a failure of the run: the episodes did not need it."""
        died = [n for n in self.names if n in run.processes.procs and run.processes.procs[n].poll() is not None]
        for n in died:
            print(f"live view: {n} exited early with code {run.processes.procs[n].returncode}; "
                  f"{run.processes.log(n)} ends:\n{log_tail(run.processes.log(n))}", file=sys.stderr)
        run.processes.stop([n for n in self.names if n in run.processes.procs and n not in died])
        return None
