"""merge_run --live-view: the live_view node (merge_live_view) beside the graph, serving it to Foxglove.

It is an observer, not part of the lockstep loop: the bridge does not wait for it, and it subscribes a topic only
while a Foxglove client watches it (merge_live_view/node.py)."""
from __future__ import annotations

from dataclasses import dataclass, field

from .launch import Action, Run

DEFAULT_ADDRESS = "127.0.0.1:8765"


def parse_address(text: str) -> tuple[str, int]:
    """'[HOST:]PORT' -> (host, port); the host defaults to 127.0.0.1 (this machine only)."""
    host, _, port = text.rpartition(":")
    try:
        number = int(port)
    except ValueError:
        raise ValueError(f"--live-view {text!r}: expected [HOST:]PORT, e.g. {DEFAULT_ADDRESS}") from None
    if not 0 <= number <= 65535:
        raise ValueError(f"--live-view {text!r}: port {number} is not in 0..65535")
    return (host.strip("[]") or "127.0.0.1"), number


@dataclass
class LiveView(Action):
    host: str
    port: int
    node: str = "live_view"        # its name in the graph description
    names: list[str] = field(default_factory=list)

    def prepare(self, run: Run) -> None:
        run.processes.start(self.node, run.command(self.node, [f"host:={self.host}", f"port:={self.port}"]))
        self.names.append(self.node)
        print(f"live view: connect Foxglove to ws://{self.host}:{self.port} (layout: "
              f"share/merge_live_view/config/merge.foxglove-layout.json)", flush=True)

    def finish(self, run: Run, results: list[dict]) -> str | None:
        run.processes.stop([n for n in self.names if n in run.processes.procs])
        return None
