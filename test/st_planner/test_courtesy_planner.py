"""The courteous ST planner (w_courtesy > 0) on constructed scenes: it waits before the conflict area rather than
cut in where the only gap would force the car behind to its braking limit, still merges where a gap lets the
follower brake comfortably, and the paper's planner (weights 0) is unchanged by the extension."""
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
COURTEOUS = replace(PAPER, w_courtesy=30.0, courtesy_comfortable_decel=2.5, w_courtesy_limit=100.0,
                    hold_before_conflict=True)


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


def test_it_waits_before_the_conflict_area_when_the_only_gaps_would_force_the_follower_to_its_limit(planners):
    paper, courteous = planners
    # a dense 7 m/s platoon, 6 m bumper gaps: a 5 m ego entering from 2 m/s makes the car behind brake at its limit
    snap = make_snapshot(ego_s=150.0, ego_v=2.0, cars=platoon(200.0, 12, 11.0), merge_s=MERGE, conflict_s=CONFLICT)
    p = paper.plan(snap)
    assert p.feasible and p.s.max() > CONFLICT, "the paper's planner creeps into the junction"
    assert imposed_along(snap, p) >= COURTEOUS.follower.decel
    c = courteous.plan(snap)
    assert c.feasible and c.source.endswith("+qp"), (c.source, c.reason)
    assert c.s.max() <= CONFLICT + 1e-6, f"entered the conflict area up to {c.s.max() - CONFLICT:.2f} m"
    assert imposed_along(snap, c) == 0.0


def test_it_merges_into_a_gap_that_lets_the_follower_brake_comfortably(planners):
    _, courteous = planners
    # the same platoon with one 60 m gap just ahead of the ego, which arrives at the platoon's speed
    cars = platoon(240.0, 5, 11.0) + platoon(130.0, 6, 11.0)
    snap = make_snapshot(ego_s=148.0, ego_v=7.0, cars=cars, merge_s=MERGE, conflict_s=CONFLICT)
    c = courteous.plan(snap)
    assert c.feasible and c.s[-1] > MERGE, f"it did not merge: s ends {c.s[-1] - MERGE:.2f} m from the merge point"
    assert imposed_along(snap, c) <= COURTEOUS.courtesy_comfortable_decel


def test_zero_courtesy_weights_are_the_paper_planner(planners):
    paper, _ = planners
    again = STPlanner(replace(PAPER, hold_before_conflict=False, courtesy_comfortable_decel=2.0))
    snap = make_snapshot(ego_s=150.0, ego_v=2.0, cars=platoon(200.0, 12, 11.0), merge_s=MERGE, conflict_s=CONFLICT)
    a, b = paper.plan(snap), again.plan(snap)
    assert np.array_equal(a.j, b.j) and a.cost == b.cost and not paper.spec.courtesy
