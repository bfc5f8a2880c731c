"""The graph description: which nodes exist and which of them make each agent (``config/graph.yaml``).

It reads like a launch_ros launch file, so that a real one can replace it without touching the nodes: a node is a
package's executable with an optional name and namespace, parameter files and values applied in order, and topic
remappings. The file is validated on load; every error names the key (``graph.yaml: nodes.st_planner.parameters[0]:
...``).
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from merge_world.config import ConfigError, check, from_dict, load_yaml, resolve_path

DEFAULT_GRAPH = "package://merge_launch/config/graph.yaml"


@dataclass(frozen=True)
class NodeDescription:
    package: str                            # the colcon package that installs the executable
    executable: str                         # lib/<package>/<executable>, as `ros2 run` finds it
    name: str = ""                          # the ROS node name (__node); "" keeps the executable's own
    namespace: str = ""                     # the ROS namespace (__ns); "" the root
    # parameter files (package://PKG/PATH, an absolute path, or relative to the working directory) and
    # {name: value} mappings, applied in this order, later ones winning (launch_ros' ``parameters``)
    parameters: tuple[Any, ...] = ()
    remappings: tuple[tuple[str, ...], ...] = ()   # [from, to] topic or service names (launch_ros' ``remappings``)
    node_class: str = ""                    # MODULE:CLASS of the node, so that the recorder can run in its process

    def __post_init__(self) -> None:
        check(bool(self.package) and bool(self.executable), "package and executable must not be empty")
        for i, p in enumerate(self.parameters):
            check(isinstance(p, (str, dict)) and bool(p), f"parameters[{i}]: expected a parameter file or a "
                                                          f"mapping of name: value, got {p!r}")
        for i, r in enumerate(self.remappings):
            check(len(r) == 2 and all(isinstance(x, str) and x for x in r), f"remappings[{i}]: expected [from, to]"
                                                                            f", got {list(r)!r}")
        check(self.namespace == "" or self.namespace.startswith("/"), f"namespace must start with /, got "
                                                                      f"{self.namespace!r}")
        check(self.node_class == "" or ":" in self.node_class, f"node_class must be MODULE:CLASS, got "
                                                               f"{self.node_class!r}")

    def ros_arguments(self, where: str, overrides: list[str] = (), remaps: list[str] = ()) -> list[str]:
        """``--ros-args`` of this node: its parameter files and values, then ``overrides`` (NAME:=VALUE), its
        remappings and then ``remaps`` (FROM:=TO)."""
        args = ["--ros-args"]
        if self.name:
            args += ["-r", f"__node:={self.name}"]
        if self.namespace:
            args += ["-r", f"__ns:={self.namespace}"]
        for i, p in enumerate(self.parameters):
            if isinstance(p, str):
                args += ["--params-file", str(resolve_path(p, f"{where}.parameters[{i}]"))]
            else:
                for k, v in p.items():
                    args += ["-p", f"{k}:={json.dumps(v) if not isinstance(v, str) else v}"]
        for o in overrides:
            args += ["-p", o]
        for src, dst in self.remappings:
            args += ["-r", f"{src}:={dst}"]
        for r in remaps:
            args += ["-r", r]
        return args


@dataclass(frozen=True)
class GraphDescription:
    nodes: dict[str, NodeDescription]
    agents: dict[str, tuple[str, ...]]      # agent -> the nodes that, with the bridge, close the loop
    default_agent: str
    recording: tuple[str, ...] = ("recorder",)   # the nodes a recorded run adds (each subscribes the world state)
    bridge: str = "sumo_bridge"             # the node that steps the world and ends the run
    source: str = field(default="", compare=False)   # the file it was read from

    def __post_init__(self) -> None:
        check(self.bridge in self.nodes, f"bridge: {self.bridge!r} is not one of nodes")
        check(self.default_agent in self.agents, f"default_agent: {self.default_agent!r} is not one of agents "
                                                 f"({', '.join(sorted(self.agents))})")
        for agent, names in self.agents.items():
            check(bool(names), f"agents.{agent}: no nodes")
            for n in names:
                check(n in self.nodes, f"agents.{agent}: {n!r} is not one of nodes ({', '.join(sorted(self.nodes))})")
        for n in self.recording:
            check(n in self.nodes, f"recording: {n!r} is not one of nodes")

    def node(self, name: str) -> NodeDescription:
        if name not in self.nodes:
            raise ConfigError(f"{self.source}: no node {name!r} (nodes: {', '.join(sorted(self.nodes))})")
        return self.nodes[name]


def load_graph(path: str | Path = DEFAULT_GRAPH) -> GraphDescription:
    """Read and validate a graph description (package://PKG/PATH or a file path)."""
    file = resolve_path(path, "graph description")
    data = load_yaml(file)
    where = file.name
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a mapping with nodes and agents, got {type(data).__name__}")
    nodes = data.get("nodes")
    if not isinstance(nodes, dict) or not nodes:
        raise ConfigError(f"{where}: nodes: expected a mapping of node name -> description")
    data = dict(data, nodes={name: from_dict(NodeDescription, spec, f"{where}: nodes.{name}")
                             for name, spec in nodes.items()})
    graph = from_dict(GraphDescription, data, where)
    return GraphDescription(**{**graph.__dict__, "source": str(file)})
