"""The supervisor's in-process terminal-state planner (terminal_plan: local) is the terminal_planner plug-in
configured from the st_planner node's installed parameter file, so it plans what the node would; a bad file or
plug-in stops start-up with an error that names it."""
from __future__ import annotations

import pytest

from merge_supervisor.node import SupervisorNodeParams, load_terminal_planner
from merge_world.config import ConfigError
from merge_world.scenes import make_snapshot
from merge_world.vehicle import load_vehicle_model
from st_planner.planner import STPlanner


def terminal_planner(**params):
    return load_terminal_planner(SupervisorNodeParams(**params), load_vehicle_model())


def test_plans_as_the_st_planner_node_configured_by_the_same_file():
    local = terminal_planner()   # package://st_planner/config/st_planner.param.yaml
    snap = make_snapshot(ego_s=120.0, ego_v=11.0, cars=[(150.0, 7.0), (138.0, 7.0)])
    a, b = local.plan(snap), STPlanner().plan(snap)   # the file holds the paper's values, STPlanner's defaults
    assert a.jerk_command == pytest.approx(b.jerk_command, abs=1e-12) and list(a.s) == pytest.approx(list(b.s))


def test_a_changed_file_changes_the_planner(tmp_path):
    f = tmp_path / "st.yaml"
    f.write_text("st_planner:\n  ros__parameters:\n    publish_command: false\n    v_star: 12.0\n")
    snap = make_snapshot(ego_s=60.0, ego_v=11.0, cars=[])
    assert terminal_planner(terminal_planner_params=str(f)).plan(snap).jerk_command != \
        STPlanner().plan(snap).jerk_command


@pytest.mark.parametrize("text, named", [
    (None, "config file not found"),
    ("other_node:\n  ros__parameters: {}\n", "no st_planner.ros__parameters"),
    ("st_planner:\n  ros__parameters:\n    v_starr: 12.0\n", "v_starr"),
    ("st_planner:\n  ros__parameters:\n    ds: -1.0\n", "ds"),
])
def test_bad_parameter_files_are_named(tmp_path, text, named):
    f = tmp_path / "st.yaml"
    if text is not None:
        f.write_text(text)
    with pytest.raises(ConfigError, match=named) as exc:
        terminal_planner(terminal_planner_params=str(f))
    assert "st.yaml" in str(exc.value)


def test_a_plugin_that_cannot_be_loaded_is_named():
    with pytest.raises(ConfigError, match="no_such_planner.node:make") as exc:
        terminal_planner(terminal_planner="no_such_planner.node:make")
    assert "terminal_plan:=service" in str(exc.value)


def test_wildcard_sections_overrides_and_rclpy_keys_apply_as_rcl_applies_them(tmp_path):
    """/** then the node's own section, then the forwarded overrides; use_sim_time and qos_overrides are rclpy's."""
    f = tmp_path / "st.yaml"
    f.write_text("/**:\n  ros__parameters:\n    use_sim_time: true\n    v_star: 12.0\n"
                 "st_planner:\n  ros__parameters:\n    qos_overrides./merge/st_plan.publisher.depth: 5\n    w5: 10.0\n")
    snap = make_snapshot(ego_s=60.0, ego_v=11.0, cars=[])
    from dataclasses import replace
    from st_planner.config import STPlannerConfig
    both = terminal_planner(terminal_planner_params=str(f))
    assert (both.cfg.v_star, both.cfg.w5) == (12.0, 10.0)
    forwarded = terminal_planner(terminal_planner_params=str(f), terminal_planner_overrides=["w5:=20.0"])
    assert forwarded.cfg.w5 == 20.0
    expected = STPlanner(replace(STPlannerConfig(), v_star=12.0, w5=20.0)).plan(snap).jerk_command
    assert forwarded.plan(snap).jerk_command == pytest.approx(expected, abs=1e-12)
    with pytest.raises(ConfigError, match="NAME:=VALUE"):
        terminal_planner(terminal_planner_params=str(f), terminal_planner_overrides=["w5=20"])
    with pytest.raises(ConfigError, match=r"terminal_planner_overrides: the value of 'w5:=\[1' is not YAML"):
        terminal_planner(terminal_planner_params=str(f), terminal_planner_overrides=["w5:=[1"])
    with pytest.raises(ConfigError, match="terminal_planner_overrides: 'w5' is given twice"):
        terminal_planner(terminal_planner_params=str(f), terminal_planner_overrides=["w5:=1.0", "w5:=2.0"])
