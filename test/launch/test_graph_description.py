"""The graph description (merge_launch's config/graph.yaml) is validated on load: every error names the key; a node
reads like a launch_ros Node (package, executable, name, namespace, parameters, remappings) and becomes the command
line `ros2 run` would get."""
from __future__ import annotations

import subprocess
import sys

import pytest

from merge_launch.description import load_graph
from merge_launch.processes import node_command
from merge_world.config import ConfigError

VALID = """
nodes:
  sumo_bridge: {package: sumo_bridge, executable: sumo_bridge_node}
  planner:
    package: st_planner
    executable: st_planner_node
    name: my_planner
    namespace: /stack
    parameters: [package://st_planner/config/st_planner.param.yaml, {w5: 20.0, publish_command: true}]
    remappings: [[/merge/st_plan, /stack/plan]]
agents: {mine: [planner]}
default_agent: mine
recording: []
"""


def write(tmp_path, text):
    f = tmp_path / "graph.yaml"
    f.write_text(text)
    return f


def test_the_shipped_description_loads_and_every_agent_names_its_nodes():
    g = load_graph()
    assert g.default_agent == "combined" and set(g.agents) >= {"combined", "st", "rl", "combined_gap"}
    assert g.agents["combined"] == ("st_planner", "ddpg_policy", "supervisor")
    assert g.nodes["supervisor_st"].parameters[1] == {"mode": "st"}
    # the product agent: the combined agent with the traffic switch and the liveness rule
    assert g.agents["product"] == ("st_planner", "ddpg_policy_switch", "supervisor_liveness")
    assert g.nodes["ddpg_policy_switch"].parameters[1] == {"switch": True}
    assert g.nodes["supervisor_liveness"].parameters[1] == {"liveness": True}


def test_a_node_becomes_its_ros_command_line(tmp_path):
    g = load_graph(write(tmp_path, VALID))
    cmd = node_command(g, "planner", ["v_star:=12.0"], ["/merge/world_state:=/w"])
    assert cmd[0].endswith("lib/st_planner/st_planner_node") and cmd[1] == "--ros-args"
    args = cmd[2:]
    assert args[:4] == ["-r", "__node:=my_planner", "-r", "__ns:=/stack"]
    assert args[4] == "--params-file" and args[5].endswith("share/st_planner/config/st_planner.param.yaml")
    # mappings after the file (later wins, as launch_ros applies them), then the overrides, then the remappings
    assert args[6:] == ["-p", "w5:=20.0", "-p", "publish_command:=true", "-p", "v_star:=12.0",
                        "-r", "/merge/st_plan:=/stack/plan", "-r", "/merge/world_state:=/w"]


@pytest.mark.parametrize("edit, named", [
    (lambda t: t.replace("executable: st_planner_node", "executable: st_planner_node\n    respawnn: true"),
     "nodes.planner: unknown key(s) respawnn"),
    (lambda t: t.replace("  sumo_bridge: {package: sumo_bridge, executable: sumo_bridge_node}\n", ""),
     "bridge: 'sumo_bridge' is not one of nodes"),
    (lambda t: t.replace("mine: [planner]", "mine: [planner, ghost]"), "agents.mine: 'ghost' is not one of nodes"),
    (lambda t: t.replace("default_agent: mine", "default_agent: yours"), "default_agent: 'yours'"),
    (lambda t: t.replace("namespace: /stack", "namespace: stack"), "nodes.planner: namespace must start with /"),
    (lambda t: t.replace("[[/merge/st_plan, /stack/plan]]", "[[/merge/st_plan]]"), "nodes.planner: remappings[0]"),
    (lambda t: t.replace("{w5: 20.0, publish_command: true}", "42"), "nodes.planner: parameters[1]"),
    (lambda t: t.replace("package: st_planner\n", "package: 7\n"), "nodes.planner.package: expected a string"),
    (lambda t: t.replace("recording: []", "recording: [recorder]"), "recording: 'recorder' is not one of nodes"),
    (lambda t: t + "extra: 1\n", "unknown key(s) extra"),
    (lambda t: "- a list\n", "expected a mapping"),
    (lambda t: "nodes: {a: [\n", "invalid YAML"),
])
def test_errors_name_the_key(tmp_path, edit, named):
    with pytest.raises(ConfigError, match="graph.yaml") as exc:
        load_graph(write(tmp_path, edit(VALID)))
    assert named in str(exc.value)


def test_a_missing_parameter_file_or_package_is_named_when_the_node_is_started(tmp_path):
    g = load_graph(write(tmp_path, VALID.replace("package://st_planner/config/st_planner.param.yaml",
                                                 "package://no_such_pkg/x.yaml")))
    with pytest.raises(ConfigError, match="no_such_pkg"):
        node_command(g, "planner")


def test_merge_run_with_a_bad_description_is_a_usage_error(tmp_path):
    bad = write(tmp_path, VALID.replace("mine: [planner]", "mine: [ghost]"))
    proc = subprocess.run([sys.executable, "-m", "merge_launch.run", "--graph", str(bad), "--no-record"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "agents.mine: 'ghost' is not one of nodes" in proc.stderr


def test_the_swap_example_of_the_interface_docs_loads_into_the_shipped_description(tmp_path):
    """docs/interface.md's "Swapping a node by configuration" block, added to config/graph.yaml as it says, is a
    valid description whose new agent starts the gap planner with its installed parameter file."""
    import re

    import yaml
    from merge_launch.description import DEFAULT_GRAPH
    from merge_world.config import resolve_path
    from graph_helpers import ROOT
    text = (ROOT / "docs" / "interface.md").read_text()
    section = text.split("## Swapping a node by configuration", 1)[1]
    block = yaml.safe_load(re.search(r"```yaml\n(.*?)```", section, re.S).group(1))
    graph = yaml.safe_load(resolve_path(DEFAULT_GRAPH, "graph description").read_text())
    for key in ("nodes", "agents"):
        graph[key].update(block[key])
    g = load_graph(write(tmp_path, yaml.safe_dump(graph)))
    agent = next(iter(block["agents"]))
    assert "gap_planner" in g.agents[agent]
    cmd = node_command(g, "gap_planner")
    assert any(str(a).endswith("gap_planner.param.yaml") for a in cmd), cmd
