"""merge_check: merge_recorder's replay whose check mode starts its nodes from the graph description.

    merge_check RECORDING.mcap --check --nodes st_planner --param st_planner:w5:=20.0

Every option of merge_recorder's replay (see --help); --nodes and --param choose and configure the nodes that
check mode starts, from the graph description (--graph)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from merge_recorder import replay
from merge_world.config import ConfigError

from .description import DEFAULT_GRAPH, load_graph
from .processes import Processes, node_command
from .run import parameter_overrides


def add_node_arguments(ap) -> None:
    ap.add_argument("--nodes", nargs="+", default=["st_planner"], help="check mode: nodes of the graph description")
    ap.add_argument("--param", action="append", default=[], metavar="NODE:NAME:=VALUE",
                    help="check mode: parameter override for a started node, e.g. st_planner:w5:=20.0")
    ap.add_argument("--graph", default=DEFAULT_GRAPH, help="the graph description (package://PKG/PATH or a file)")


class GraphNodes:
    """replay.NodeLauncher over a graph description: the named nodes, each as merge_run starts it."""

    def __init__(self, args) -> None:
        try:
            self.graph = load_graph(args.graph)
            self.overrides = parameter_overrides(self.graph, args.param)
            for n in args.nodes:
                self.graph.node(n)
        except (ConfigError, ValueError) as exc:
            raise SystemExit(f"replay: {exc}") from None
        self.names, self.params = list(args.nodes), list(args.param)
        self.processes: Processes | None = None

    def start(self, log_dir: Path) -> dict[str, subprocess.Popen]:
        self.processes = Processes(log_dir)
        for name in self.names:
            self.processes.start(name, node_command(self.graph, name, self.overrides.get(name, [])))
        return self.processes.procs

    def stop(self) -> None:
        if self.processes is not None:
            self.processes.stop()


def main(argv=None) -> int:
    return replay.main(argv, add_node_arguments, GraphNodes)


if __name__ == "__main__":
    sys.exit(main())
