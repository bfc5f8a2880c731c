"""Faults injected into the running graph (merge_launch.fault_scenarios holds the scenarios and what each must show): a lost
policy, ST planner, supervisor or recorder, restarted nodes rejoining, dropped and delayed messages."""
from __future__ import annotations

import pytest
from merge_launch import fault_scenarios as faults

pytestmark = pytest.mark.graph


# the quick suite: a node lost, the run outliving it, and restarted to rejoin (the ST planner); the others under --full
# (a recorder killed -9: test_recorder_graph.py's kill9 case is quick)
FULL_ONLY = ("policy_lost", "recorder_lost", "supervisor_lost", "rl_plan_drop", "world_delay")


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in FULL_ONLY else n
                                  for n in faults.SCENARIOS])
def test_fault_scenario(name, tmp_path):
    run, failures = faults.run_scenario(name, tmp_path)
    assert not failures, f"{name}: {failures}\n{run['log']}"
