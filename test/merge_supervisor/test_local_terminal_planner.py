"""The supervisor's in-process terminal-state planner (terminal_plan: local) is configured from the st_planner node's
parameter file, so it plans what the node would; a bad file stops start-up with an error that names it."""
from __future__ import annotations

import pytest

from merge_supervisor.node import local_st_planner
from st_planner.planner import STPlanner
from st_planner.scenes import make_snapshot
from sumo_bridge.config import ConfigError


def test_plans_as_the_st_planner_node_configured_by_the_same_file():
    local = local_st_planner("config/st_planner.param.yaml")
    snap = make_snapshot(ego_s=120.0, ego_v=11.0, cars=[(150.0, 7.0), (138.0, 7.0)])
    a, b = local.plan(snap), STPlanner().plan(snap)   # the file holds the paper's values, STPlanner's defaults
    assert a.jerk_command == pytest.approx(b.jerk_command, abs=1e-12) and list(a.s) == pytest.approx(list(b.s))


def test_a_changed_file_changes_the_planner(tmp_path):
    f = tmp_path / "st.yaml"
    f.write_text("st_planner:\n  ros__parameters:\n    publish_command: false\n    v_star: 12.0\n")
    snap = make_snapshot(ego_s=60.0, ego_v=11.0, cars=[])
    assert local_st_planner(str(f)).plan(snap).jerk_command != STPlanner().plan(snap).jerk_command


@pytest.mark.parametrize("text, named", [
    (None, "cannot read"),
    ("other_node:\n  ros__parameters: {}\n", "cannot read"),
    ("st_planner:\n  ros__parameters:\n    v_starr: 12.0\n", "v_starr"),
    ("st_planner:\n  ros__parameters:\n    ds: -1.0\n", "ds"),
])
def test_bad_parameter_files_are_named(tmp_path, text, named):
    f = tmp_path / "st.yaml"
    if text is not None:
        f.write_text(text)
    with pytest.raises(ConfigError, match=named) as exc:
        local_st_planner(str(f))
    assert "st_planner_params" in str(exc.value)
