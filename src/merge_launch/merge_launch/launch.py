"""One run of the graph as the launcher holds it: the description, the processes, and what the actions add to the
nodes' command lines. Actions (recording, faults, relays) are composed into a run; each acts at three moments:

- ``prepare(run)``: before the graph's nodes start (its own processes first, parameter overrides, remappings);
- ``on_tick(run, tick)``: every run tick (/clock), only for actions with ``needs_ticks``;
- ``finish(run, results)``: after the graph's nodes stopped; returns a problem that fails the run, or None.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from .description import GraphDescription
from .processes import Processes, node_command


@dataclass
class Run:
    graph: GraphDescription
    agent: str
    processes: Processes
    overrides: dict[str, list[str]] = field(default_factory=dict)   # NAME:=VALUE per node
    remaps: dict[str, list[str]] = field(default_factory=dict)      # FROM:=TO per node
    # a node's command as an action changes it (the recorder in a node's process); restarts use the plain one
    wrappers: dict[str, Callable[[list[str]], list[str]]] = field(default_factory=dict)
    world_readers: int = 0      # world-state subscribers the actions add (the bridge waits for them)
    result_readers: int = 0     # EpisodeResult subscribers the actions add
    loop_priority: str = "normal"   # CPU priority of the loop's nodes: the bridge and the agent's (processes.py)

    @property
    def agent_nodes(self) -> list[str]:
        return list(self.graph.agents[self.agent])

    def command(self, name: str, overrides: list[str] = ()) -> list[str]:
        return node_command(self.graph, name, [*self.overrides.get(name, []), *overrides], self.remaps.get(name, []))

    def start_node(self, name: str, overrides: list[str] = ()) -> None:
        """Start graph node ``name``, a node of the loop at ``loop_priority``; a restart (faults) starts it with its
        first, plain command."""
        cmd = self.command(name, overrides)
        wrapped = self.wrappers.get(name, lambda c: c)(cmd)
        loop = name == self.graph.bridge or name in self.agent_nodes
        self.processes.start(name, wrapped, self.loop_priority if loop else "normal")
        self.processes.commands[name] = cmd


class Action:
    needs_ticks = False
    observer = False   # its nodes only watch the graph: their death does not stop the run (the action reports it)

    def prepare(self, run: Run) -> None:
        pass

    def on_tick(self, run: Run, tick: int) -> None:
        pass

    def finish(self, run: Run, results: list[dict]) -> str | None:
        return None
