"""The courteous ST planner (courtesy on) on constructed scenes: it waits before the conflict area rather than cut
in where the only gap would force the car behind to its braking limit, still merges where a gap lets the follower
brake comfortably, and with courtesy off its weights change nothing (the paper's planner)."""
from dataclasses import replace

import numpy as np
import pytest

from merge_world.courtesy import follower_reaction
from merge_world.prediction import predict_obstacles
from merge_world.scenes import make_snapshot
from st_planner.config import STPlannerConfig
from st_planner.planner import STPlanner

MERGE, CONFLICT = 161.5, 152.0
PAPER = STPlannerConfig()
COURTEOUS = replace(PAPER, courtesy=True)


@pytest.fixture(scope="module")
def planners():
    return STPlanner(PAPER), STPlanner(COURTEOUS)


def platoon(front: float, n: int, spacing: float, speed: float = 7.0):
    return [(front - k * spacing, speed) for k in range(n)]


def imposed_along(snap, plan) -> float:
    """The strongest deceleration the plan imposes on its follower, the cars predicted by f-hat."""
    S, V, L = predict_obstacles(snap, plan.t)
    r = follower_reaction(COURTEOUS.follower)
    return max(r.imposed_decel(plan.s[k], snap.ego.length, plan.v[k], plan.a[k], snap.conflict_start, S[:, k],
                               V[:, k], L) for k in range(plan.t.size))


def entry_time(plan) -> float:
    """When the plan's front enters the conflict area (inf: it does not, within the horizon)."""
    inside = np.nonzero(plan.s > CONFLICT)[0]
    return float(plan.t[inside[0]]) if inside.size else np.inf


def test_it_waits_for_a_gap_instead_of_cutting_in_where_the_follower_would_brake_beyond_its_limit(planners):
    paper, courteous = planners
    # 7 m/s cars 6 m apart (bumper) pass the junction's entry, then a 30 m gap: a 5 m ego at 2 m/s, 2 m before it
    cars = platoon(163.0, 4, 11.0) + platoon(90.0, 4, 11.0)
    snap = make_snapshot(ego_s=150.0, ego_v=2.0, cars=cars, merge_s=MERGE, conflict_s=CONFLICT)
    p, c = paper.plan(snap), courteous.plan(snap)
    assert p.feasible and entry_time(p) < 1.5, "the paper's planner creeps into the junction at once"
    assert imposed_along(snap, p) > COURTEOUS.follower.decel
    assert c.feasible and c.source.endswith("+qp"), (c.source, c.reason)
    assert entry_time(c) > entry_time(p) + 1.5, f"entered at {entry_time(c):.1f} s, the paper's at {entry_time(p):.1f} s"
    assert imposed_along(snap, c) <= 3.0   # the metric's comfortable level


def test_where_every_gap_forces_the_limit_it_still_merges(planners):
    _, courteous = planners
    # a dense platoon without end: the cost is bounded, so the ego takes a gap instead of waiting for ever
    snap = make_snapshot(ego_s=150.0, ego_v=2.0, cars=platoon(200.0, 12, 11.0), merge_s=MERGE, conflict_s=CONFLICT)
    c = courteous.plan(snap)
    assert c.feasible and entry_time(c) < np.inf


def test_it_merges_into_a_gap_that_lets_the_follower_brake_comfortably(planners):
    _, courteous = planners
    # the same platoon with one 60 m gap just ahead of the ego, which arrives at the platoon's speed
    cars = platoon(240.0, 5, 11.0) + platoon(130.0, 6, 11.0)
    snap = make_snapshot(ego_s=148.0, ego_v=7.0, cars=cars, merge_s=MERGE, conflict_s=CONFLICT)
    c = courteous.plan(snap)
    assert c.feasible and c.s[-1] > MERGE, f"it did not merge: s ends {c.s[-1] - MERGE:.2f} m from the merge point"
    assert imposed_along(snap, c) <= COURTEOUS.courtesy_comfortable_decel


def test_with_courtesy_off_its_weights_change_nothing(planners):
    paper, _ = planners
    again = STPlanner(replace(PAPER, w_courtesy=99.0, w_courtesy_limit=1e6, hold_before_conflict=False))
    snap = make_snapshot(ego_s=150.0, ego_v=2.0, cars=platoon(200.0, 12, 11.0), merge_s=MERGE, conflict_s=CONFLICT)
    a, b = paper.plan(snap), again.plan(snap)
    assert np.array_equal(a.j, b.j) and a.cost == b.cost and not paper.spec.courtesy
