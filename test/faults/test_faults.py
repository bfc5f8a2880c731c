"""Faults injected into the running graph (scripts/faults.py holds the scenarios and what each must show): a lost
policy, ST planner, supervisor or recorder, restarted nodes rejoining, dropped and delayed messages."""
from __future__ import annotations

import sys

import pytest

from graph_helpers import ROOT

sys.path.insert(0, str(ROOT / "scripts"))
import faults  # noqa: E402

pytestmark = pytest.mark.graph


@pytest.mark.parametrize("name", list(faults.SCENARIOS))
def test_fault_scenario(name, tmp_path):
    run, failures = faults.run_scenario(name, tmp_path)
    assert not failures, f"{name}: {failures}\n{run['log']}"
