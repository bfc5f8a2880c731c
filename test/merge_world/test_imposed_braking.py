"""The braking the merge imposes on the highway cars behind the ego (merge_world.imposed_braking), on constructed
ticks: only cars behind the ego, within range, from when the ego reaches the merge area, count."""
from __future__ import annotations

from collections import namedtuple

import pytest

from merge_world.config import ConfigError
from merge_world.imposed_braking import ImposedBraking, ImposedBrakingRule

Car = namedtuple("Car", "id s speed accel")
MERGE_S = 150.0


def run(ticks):
    """ticks: (ego_s, [Car, ...]) per tick -> the rule's figures."""
    rule = ImposedBraking(ImposedBrakingRule(merge_area=30.0, follower_range=100.0, comfortable_decel=3.0,
                                             limit_decel=6.0, standstill_speed=0.1))
    for ego_s, cars in ticks:
        rule.update(ego_s, MERGE_S, cars)
    return rule


def test_braking_before_the_merge_area_or_ahead_of_the_ego_or_out_of_range_is_not_the_merge_s_doing():
    r = run([(100.0, [Car("a", 90.0, 20.0, -6.0)]),                 # ego 50 m before the merge point: not yet
             (125.0, [Car("b", 140.0, 20.0, -5.0),                  # ahead of the ego
                      Car("c", 20.0, 20.0, -5.0)])])                # 105 m behind: out of range
    assert (r.imposed_max_brake, r.hard_braking_cars, r.imposed_at_limit, r.follower_standstill) == \
        (0.0, 0, False, False)


def test_a_follower_braking_hard_to_its_limit_and_to_a_stop_is_counted_once_per_car():
    r = run([(121.0, [Car("f", 110.0, 8.0, -2.0), Car("g", 60.0, 10.0, -3.5)]),   # in the merge area from here
             (130.0, [Car("f", 111.0, 4.0, -6.0), Car("g", 61.0, 9.0, -3.5)]),
             (140.0, [Car("f", 111.2, 0.0, -4.0)])])
    assert r.imposed_max_brake == 6.0
    assert r.hard_braking_cars == 2            # f and g, each once
    assert r.imposed_at_limit and r.follower_standstill


def test_a_car_that_was_never_seen_moving_is_no_standstill_the_merge_caused():
    r = run([(125.0, [Car("q", 100.0, 0.0, 0.0)]), (126.0, [Car("q", 100.0, 0.0, 0.0)])])
    assert not r.follower_standstill and r.hard_braking_cars == 0


def test_the_thresholds_are_validated():
    with pytest.raises(ConfigError):
        ImposedBrakingRule(comfortable_decel=7.0, limit_decel=6.0)
