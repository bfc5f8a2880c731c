"""Shared fixtures for the ROS-free SUMO scenario core (sumo_bridge).

libsumo runs ONE simulation per process, so each test module shares one MergeSimulation (module scope); the
simulation reloads the network on every reset, so tests stay independent of one another.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from sumo_bridge.network import sumo_home
from sumo_bridge.simulation import MergeSimulation

sys.path.insert(0, str(Path(__file__).resolve().parent))  # for sumo_helpers under any --import-mode


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: long statistical check (skipped unless the suite runs with --full)")


@pytest.fixture(scope="module")
def sim():
    s = MergeSimulation()
    yield s
    s.close()


@pytest.fixture(scope="module")
def ls():
    """The libsumo module, for white-box checks against SUMO's own state (imported once SUMO_HOME is set)."""
    os.environ.setdefault("SUMO_HOME", str(sumo_home()))
    import libsumo
    return libsumo
