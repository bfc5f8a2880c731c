"""A snapshot is validated once: validate_snapshot marks what it passed, and f-hat's rollout marks the states it builds
from a validated snapshot under finite commands, so the planners do not check them again. Nothing else is marked:
not a snapshot built from outside input, not a rollout state under a non-finite command, not a copy made with
dataclasses.replace."""
from __future__ import annotations

import dataclasses
import math

import pytest

from merge_world.prediction import rollout_world
from merge_world.scenes import make_snapshot
from merge_world.world import VehicleState, is_validated, validate_snapshot


def scene():
    return make_snapshot(ego_s=100.0, ego_v=12.0, cars=[(150.0, 7.0), (160.0, 7.0)])


def test_validation_marks_what_it_passed_and_only_that():
    snap = scene()
    assert not is_validated(snap)
    validate_snapshot(snap)
    assert is_validated(snap)
    assert snap == scene()                        # the mark is not a field: equality is unchanged
    bad = dataclasses.replace(snap, ego=VehicleState("ego", 0.0, 0.0, 100.0, math.nan, 0.0, 5.0))
    assert not is_validated(bad)                  # a new snapshot, built from anything, is checked again
    with pytest.raises(ValueError, match="not finite"):
        validate_snapshot(bad)


def test_the_rollout_marks_its_states_only_from_a_validated_snapshot_and_under_finite_commands():
    raw = scene()
    states, *_ = rollout_world(raw, 3, lambda i, x: 1.0)
    assert not any(is_validated(x) for x in states[1:])          # built from an unchecked snapshot
    checked = scene()
    validate_snapshot(checked)
    states, *_ = rollout_world(checked, 3, lambda i, x: 1.0)
    assert all(is_validated(x) for x in states[1:])
    for x in states[1:]:
        x.__dict__.pop("_validated")
        validate_snapshot(x)                      # and each of them would have passed
    states, *_ = rollout_world(checked, 3, lambda i, x: math.nan)
    assert not any(is_validated(x) for x in states[1:])
    with pytest.raises(ValueError, match="not finite"):
        validate_snapshot(states[1])
