import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st, HealthCheck

from merge_world.world import EgoPath, route_gap
from st_planner.planner import STPlanner, profile_min_gap, validate_snapshot
from merge_world.kinematics import ego_step
from merge_world.prediction import predict_obstacles, step_world
from merge_world.scenes import make_snapshot, random_scene, MERGE_S

TOL = 1e-6


@pytest.fixture(scope="module")
def planner():
    return STPlanner()


def check_limits(p, cfg):
    assert np.all(p.v >= cfg.v_min - TOL) and np.all(p.v <= cfg.v_max + TOL)
    assert np.all(p.a[1:] >= cfg.a_min - TOL) and np.all(p.a[1:] <= cfg.a_max + TOL)
    assert np.all(p.j >= cfg.j_min - TOL) and np.all(p.j <= cfg.j_max + TOL)


def min_route_gap(snap, p):
    S, _, L = predict_obstacles(snap, p.t)
    g = math.inf
    for k in range(p.t.size):
        for m in range(S.shape[0]):
            g = min(g, route_gap(p.s[k], snap.ego.length, S[m, k], L[m], snap.merge_s))
    return g


def check_plan_consistency(snap, p, cfg):
    assert p.t == pytest.approx(np.arange(cfg.n_ticks + 1) * cfg.tick_dt)
    assert p.s[0] == snap.ego.s and p.v[0] == snap.ego.speed and p.a[0] == snap.ego.accel
    assert p.jerk_command == p.j[1]
    # the plan is exactly the ego_step roll-out of its jerks (what the simulator bridge will do)
    s, v, a = snap.ego.s, snap.ego.speed, snap.ego.accel
    for k in range(1, p.t.size):
        s, v, a, _ = ego_step(s, v, a, p.j[k], cfg.tick_dt, cfg.limits)
        assert (s, v, a) == pytest.approx((p.s[k], p.v[k], p.a[k]), abs=1e-9)


def test_random_scenes_limits_and_no_overlap(planner):
    cfg = planner.cfg
    rng = np.random.default_rng(3)
    sources = {}
    for _ in range(300):
        snap = random_scene(rng)
        p = planner.plan(snap)
        sources[p.source] = sources.get(p.source, 0) + 1
        check_limits(p, cfg)
        check_plan_consistency(snap, p, cfg)
        g = min_route_gap(snap, p)
        assert profile_min_gap(snap, p) == pytest.approx(g) or (g == math.inf)
        assert p.min_gap == pytest.approx(g) or g == math.inf
        if p.feasible:
            assert g >= 0.0, (p.source, g)
            assert p.source in ("dp+qp", "exact_search+qp", "dp_only") and math.isfinite(p.cost)
        else:
            assert p.source == "braking" and p.reason
    print(sources)
    assert sources.get("dp+qp", 0) > 200


def test_closed_loop_under_fhat_stays_safe(planner):
    """Driving f-hat with the plans' jerk commands: once a plan is feasible, the ego never overlaps a car."""
    cfg = planner.cfg
    rng = np.random.default_rng(11)
    checked = 0
    for scene in range(4):
        snap = random_scene(rng, ego_a=0.0)
        was_feasible = False
        for _ in range(120):
            p = planner.plan(snap)
            check_limits(p, cfg)
            was_feasible |= p.feasible
            snap = step_world(snap, p.jerk_command, snap.dt)
            if was_feasible:
                checked += 1
                for o in snap.others:
                    assert route_gap(snap.ego.s, snap.ego.length, o.s, o.length, snap.merge_s) >= -1e-9
            if snap.ego.s >= snap.goal_s:
                break
        assert was_feasible, f"scene {scene}: no plan was ever feasible, so nothing was checked"
    assert checked >= 100, f"only {checked} steps checked"


def test_infeasible_scene_brakes_within_jerk_limits(planner):
    cfg = planner.cfg
    # a car sitting just past the merge, another one following it; the ego 3 m before the merge at 20 m/s
    snap = make_snapshot(ego_s=MERGE_S - 3.0, ego_v=20.0, ego_a=0.0,
                         cars=[(MERGE_S + 3.0, 0.0), (MERGE_S - 15.0, 8.0)])
    p = planner.plan(snap)
    assert not p.feasible and p.source == "braking" and "no collision-free path" in p.reason
    check_limits(p, cfg)
    check_plan_consistency(snap, p, cfg)
    assert np.all(np.diff(p.v) <= 1e-12)
    assert p.j[1] == pytest.approx(cfg.j_min)        # brakes at once
    assert p.a.min() == pytest.approx(cfg.a_min)
    assert p.v[-1] == pytest.approx(0.0, abs=1e-9) and p.a[-1] == pytest.approx(0.0, abs=1e-9)


def test_blocked_merge_far_away_stops_before_it(planner):
    snap = make_snapshot(ego_s=MERGE_S - 60.0, ego_v=15.0, cars=[(MERGE_S + 3.0, 0.0)])
    p = planner.plan(snap)
    assert p.feasible and p.source.endswith("qp")
    assert p.s[-1] <= MERGE_S + 1e-6 and min_route_gap(snap, p) >= 0


def test_free_road_accelerates(planner):
    snap = make_snapshot(ego_s=50.0, ego_v=15.0)
    p = planner.plan(snap)
    assert p.feasible and p.source == "dp+qp" and p.v[-1] > 15.0 and p.jerk_command > 0


def test_exact_fallback_reported(planner):
    """Forcing the exact search (fast DP disabled) still yields a feasible, validated plan."""
    snap = make_snapshot(ego_s=MERGE_S - 40.0, ego_v=12.0, cars=[(MERGE_S + 20.0, 10.0), (MERGE_S - 10.0, 10.0)])
    Slat = predict_obstacles(snap, planner.t_lat)[0]
    F = Slat - snap.ego.s
    R = np.maximum(Slat - 5.0, MERGE_S) - snap.ego.s
    on = Slat > MERGE_S
    r = planner.lattice.solve(12.0, 0.0, 5.0, F, R, on, force_exact=True)
    assert r.found and r.source == "exact_search"
    # validated: its path keeps every limit and clears every car (path_cost is inf otherwise), at the cost reported
    assert planner.lattice.path_cost(r.cells, 12.0, 0.0, 5.0, F, R, on) == pytest.approx(r.cost, rel=1e-12)
    # the search is for feasibility, not cost: the DP's optimised path here is no costlier
    r2 = planner.lattice.solve(12.0, 0.0, 5.0, F, R, on)
    assert r2.source == "dp" and r2.cost <= r.cost + 1e-9


# ---------------------------------------------------------------------------------------------- input validation
def test_nan_and_empty_inputs(planner):
    snap = make_snapshot(ego_s=10.0, cars=[(150.0, 10.0)])
    bad = replace(snap, ego=replace(snap.ego, speed=float("nan")))
    with pytest.raises(ValueError, match=r"speed.*'ego'"):
        planner.plan(bad)
    bad = replace(snap, others=(replace(snap.others[0], s=float("inf")),))
    with pytest.raises(ValueError, match=r"'s'.*'car0'"):
        planner.plan(bad)
    bad = replace(snap, others=(replace(snap.others[0], speed=-1.0),))
    with pytest.raises(ValueError, match=r"speed.*'car0'.*negative"):
        planner.plan(bad)
    bad = replace(snap, merge_s=float("nan"))
    with pytest.raises(ValueError, match="merge_s"):
        planner.plan(bad)
    # a bad route geometry is refused when it is built, so no snapshot can carry one
    with pytest.raises(ValueError, match="s_points"):
        EgoPath(np.array([]), np.array([]), np.array([]))
    with pytest.raises(ValueError, match="x_points"):
        EgoPath(np.array([0.0, 1.0]), np.array([0.0, np.nan]), np.array([0.0, 0.0]))
    with pytest.raises(ValueError, match="path"):
        planner.plan(replace(snap, path="not a path"))



def test_a_world_state_on_another_tick_is_refused_naming_both(planner):
    """The plan's grid is tick_dt: a source at another rate gets an error that says so, not a plan whose first jerk
    and samples are meant for other times (Algorithm 1 compares the policy's rollout with it sample by sample)."""
    snap = make_snapshot(ego_s=10.0, cars=[(150.0, 10.0)])
    with pytest.raises(ValueError, match=r"'dt' \(0\.1 s\) differs from the planner's tick_dt \(0\.2 s\)"):
        planner.plan(replace(snap, dt=0.1))
    assert planner.plan(snap).feasible
    # a planner configured for the source's tick builds (its warm-up plans on its own tick) and plans it
    from st_planner.config import STPlannerConfig
    fast = STPlanner(STPlannerConfig(tick_dt=0.1))
    assert fast.plan(replace(snap, dt=0.1)).feasible
    with pytest.raises(ValueError, match=r"'dt' \(0\.2 s\) differs from the planner's tick_dt \(0\.1 s\)"):
        fast.plan(snap)


_FIELDS = ("x", "y", "s", "speed", "accel", "length")


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(who=st.integers(0, 2), field=st.sampled_from(_FIELDS),
       value=st.sampled_from([float("nan"), float("inf"), float("-inf")]))
def test_property_non_finite_rejected(who, field, value):
    snap = make_snapshot(ego_s=10.0, cars=[(150.0, 10.0), (170.0, 10.0)])
    if who == 0:
        snap = replace(snap, ego=replace(snap.ego, **{field: value}))
        vid = "ego"
    else:
        others = list(snap.others)
        others[who - 1] = replace(others[who - 1], **{field: value})
        vid = others[who - 1].id
        snap = replace(snap, others=tuple(others))
    with pytest.raises(ValueError) as e:
        validate_snapshot(snap)
    assert field in str(e.value) and vid in str(e.value)


@settings(max_examples=60, deadline=None)
@given(v=st.floats(0.0, 30.0), a=st.floats(-2.0, 2.0), d=st.floats(0.0, 160.0),
       cars=st.lists(st.tuples(st.floats(-60.0, 100.0), st.floats(0.0, 15.0)), max_size=6))
def test_property_valid_inputs_give_valid_plans(v, a, d, cars):
    # only states from which a jerk-limited continuation exists (e.g. v = 0 with a < 0 has none)
    assume(a >= 0 or v >= a * a / 10.0 + 0.5)
    assume(a <= 0 or v + a * a / 10.0 + a * 0.2 <= 30.0)
    planner = _shared()
    ego_s = MERGE_S - d
    snap = make_snapshot(ego_s=ego_s, ego_v=v, ego_a=a, cars=[(MERGE_S + c, w) for c, w in cars])
    p = planner.plan(snap)
    check_limits(p, planner.cfg)
    if p.feasible:
        assert min_route_gap(snap, p) >= 0


_P = []


def _shared():
    if not _P:
        _P.append(STPlanner())
    return _P[0]
