"""Faults injected into the running graph (merge_launch.fault_scenarios holds the scenarios and what each must show): a lost
policy, ST planner, supervisor or recorder, restarted nodes rejoining, dropped and delayed messages."""
from __future__ import annotations

import pytest
from merge_launch import fault_scenarios as faults

pytestmark = pytest.mark.graph


@pytest.mark.parametrize("name", list(faults.SCENARIOS))
def test_fault_scenario(name, tmp_path):
    run, failures = faults.run_scenario(name, tmp_path)
    assert not failures, f"{name}: {failures}\n{run['log']}"
