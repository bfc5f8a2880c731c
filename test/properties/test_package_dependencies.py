"""The package structure as a rule: a node package imports nothing of ours but merge_interfaces and merge_world
(and itself), merge_world imports none of our packages, nobody but the tools (the offline tools and the launcher,
whose benchmarks and summaries run the simulator or its metrics) imports sumo_bridge, and each
package.xml declares exactly the packages of ours its code imports."""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src"
OURS = {p.name for p in SRC.iterdir() if (p / "package.xml").is_file()}
NODE_PACKAGES = ("st_planner", "ddpg_policy", "merge_supervisor", "merge_recorder", "gap_planner")
SIMULATOR = {"libsumo", "sumo", "sumolib", "traci"}


def imported_top_levels(package: str) -> dict[str, set[str]]:
    """Top-level module names imported anywhere in a package's Python code -> the files importing them."""
    out: dict[str, set[str]] = {}
    for f in (SRC / package).rglob("*.py"):
        if f.name == "setup.py":
            continue
        for node in ast.walk(ast.parse(f.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            for n in names:
                out.setdefault(n.split(".")[0], set()).add(str(f.relative_to(SRC)))
    return out


def declared(package: str) -> set[str]:
    xml = (SRC / package / "package.xml").read_text()
    return set(re.findall(r"<(?:exec_|build_)?depend>([^<]+)</", xml))


@pytest.mark.parametrize("package", NODE_PACKAGES)
def test_a_node_package_needs_only_the_interfaces_and_the_world_model(package):
    imports = imported_top_levels(package)
    ours = {m for m in imports if m in OURS} - {package}
    assert ours <= {"merge_interfaces", "merge_world"}, {m: imports[m] for m in ours - {"merge_interfaces", "merge_world"}}
    assert not SIMULATOR & set(imports), {m: imports[m] for m in SIMULATOR & set(imports)}


def test_the_world_model_imports_none_of_our_packages_and_no_simulator():
    imports = imported_top_levels("merge_world")
    assert not ({m for m in imports if m in OURS} - {"merge_world", "merge_interfaces"})
    assert not SIMULATOR & set(imports)


def test_only_the_tools_import_the_simulator_bridge():
    importers = [p for p in OURS - {"sumo_bridge"} if "sumo_bridge" in imported_top_levels(p)]
    assert sorted(importers) == ["merge_launch", "merge_offline"], importers


@pytest.mark.parametrize("package", sorted(OURS - {"merge_interfaces"}))
def test_package_xml_declares_the_packages_of_ours_it_imports(package):
    ours = {m for m in imported_top_levels(package) if m in OURS} - {package}
    assert ours == declared(package) & OURS, (ours, declared(package) & OURS)
