"""The lattice DP (with its exact fallback) against brute-force enumeration on small lattices."""
import collections
import math

import numpy as np
import pytest

from merge_world.world import route_gap
from st_planner.lattice import LatticeSpec, STLattice
from st_planner.config import STPlannerConfig

SMALL = dict(dt=0.5, ds=0.25, n_cells=121)   # v unit 0.5 m/s, a unit 1 m/s^2, j unit 2 m/s^3


def brute_force(spec, v0, a0, ego_s, ego_len, cars, merge_s):
    """Independent enumeration of every lattice path; returns (optimal cost or inf, number of feasible paths)."""
    K, dt, ds = spec.n_layers, spec.dt, spec.ds
    tol = 1e-9

    def node_cost(i, k):
        d = min((route_gap(ego_s + i * ds, ego_len, s + v * k * dt, L, merge_s) for (s, v, L) in cars),
                default=math.inf)
        if d < 0:
            return None
        if d == math.inf:
            return 0.0
        return spec.w1 if d < spec.d_c else spec.w2 / d

    if node_cost(0, 0) is None:
        return math.inf, 0
    best = [math.inf, 0]

    def rec(k, i, v, a, c):
        if k == K - 1:
            best[1] += 1
            best[0] = min(best[0], c)
            return
        for i2 in range(i, spec.n_cells):
            v2 = (i2 - i) * ds / dt
            if v2 > spec.v_max + tol:
                break
            a2 = (v2 - v) / dt
            j2 = (a2 - a) / dt
            if not (spec.a_min - tol <= a2 <= spec.a_max + tol and spec.j_min - tol <= j2 <= spec.j_max + tol):
                continue
            nc = node_cost(i2, k + 1)
            if nc is None:
                continue
            rec(k + 1, i2, v2, a2, c + dt * (nc + spec.w3 * (v2 - spec.v_star) ** 2 + spec.w4 * a2 ** 2
                                           + spec.w5 * j2 ** 2))

    rec(0, 0, v0, a0, 0.0)
    return best[0], best[1]


def lattice_inputs(spec, ego_s, cars, merge_s):
    t = np.arange(spec.n_layers) * spec.dt
    F = np.array([[s + v * tk for tk in t] for (s, v, L) in cars]).reshape(-1, spec.n_layers)
    Ls = np.array([L for (_, _, L) in cars]).reshape(-1, 1)
    return F - ego_s, np.maximum(F - Ls, merge_s) - ego_s, F > merge_s


def random_small_scene(rng):
    merge_s = 100.0
    ego_s = merge_s - rng.uniform(0.0, 15.0)
    v0 = rng.uniform(0.0, 12.0)
    a0 = rng.uniform(-3.0, 3.0)
    cars = []
    for _ in range(rng.integers(1, 4)):
        cars.append((merge_s + rng.uniform(-15.0, 20.0), rng.uniform(0.0, 12.0), 5.0))
    return v0, a0, ego_s, cars, merge_s


@pytest.mark.parametrize("n_layers,n_scenes,seed", [(5, 250, 1), (6, 60, 2)])
def test_dp_with_fallback_finds_a_path_exactly_when_brute_force_does(n_layers, n_scenes, seed):
    """Completeness (the exact fallback), validity (a path's reported cost is its true cost, never below the
    brute-force optimum). The fast DP is approximate by design (lattice.py), so its cost is not asserted equal to
    the optimum: it was above it in 1 of 203 feasible scenes (5 layers) and 5 of 49 (6 layers), printed below."""
    spec = LatticeSpec(n_layers=n_layers, **SMALL)
    lat = STLattice(spec)
    rng = np.random.default_rng(seed)
    counts = {"feasible": 0, "infeasible": 0, "dp_suboptimal": 0}
    for _ in range(n_scenes):
        v0, a0, ego_s, cars, merge_s = random_small_scene(rng)
        opt, n_paths = brute_force(spec, v0, a0, ego_s, 5.0, cars, merge_s)
        F, R, on = lattice_inputs(spec, ego_s, cars, merge_s)
        res = lat.solve(v0, a0, 5.0, F, R, on)
        assert res.found == (n_paths > 0), (v0, a0, ego_s, cars)
        ex = lat.solve(v0, a0, 5.0, F, R, on, force_exact=True)
        assert ex.found == (n_paths > 0), (v0, a0, ego_s, cars)
        if n_paths:
            counts["feasible"] += 1
            for r in (res, ex):
                assert r.cost >= opt - 1e-6 * max(1.0, abs(opt))
                # the returned path is valid and its reported cost is its true cost
                assert lat.path_cost(r.cells, v0, a0, 5.0, F, R, on) == pytest.approx(r.cost, rel=1e-12)
            counts["dp_suboptimal"] += res.cost > opt * (1 + 1e-9) + 1e-9
        else:
            counts["infeasible"] += 1
    print(counts)
    assert counts["feasible"] > 10 and counts["infeasible"] > 10   # the scenes exercise both outcomes


def test_exact_search_rescues_a_dp_miss():
    """A scene where the fast DP (one history per node) finds nothing, yet a path exists: the fallback finds it."""
    spec = LatticeSpec(n_layers=6, **SMALL)
    lat = STLattice(spec)
    rng = np.random.default_rng(7)
    found = 0
    for _ in range(3000):
        v0, a0, ego_s, cars, merge_s = random_small_scene(rng)
        F, R, on = lattice_inputs(spec, ego_s, cars, merge_s)
        r_dp = lat.solve(v0, a0, 5.0, F, R, on, exact_fallback=False)
        if r_dp.found:
            continue
        r = lat.solve(v0, a0, 5.0, F, R, on)
        if r.found:
            assert r.source == "exact_search"
            opt, n = brute_force(spec, v0, a0, ego_s, 5.0, cars, merge_s)
            assert n > 0 and r.cost >= opt - 1e-6 * max(1.0, opt)
            found += 1
            if found >= 3:
                break
    assert found >= 1, "no DP miss found among the random scenes"


def test_full_lattice_dimensions_and_free_road():
    cfg = STPlannerConfig(warmup=False)
    spec = LatticeSpec.from_config(cfg)
    assert (spec.n_layers, spec.n_cells, spec.n_v, spec.d2_min, spec.d2_max) == (18, 3001, 181, -10, 8)
    lat = STLattice(spec)
    empty = np.zeros((0, 18))
    r = lat.solve(15.0, 0.0, 5.0, empty, empty, empty.astype(bool))
    assert r.found and r.source == "dp"
    v = np.diff(r.s) / spec.dt
    assert np.all(np.diff(v) >= -1e-9)          # free road: speeds up towards v* = 30
    assert r.s[-1] <= 150.0 + 1e-9


def test_start_inside_obstacle_is_reported():
    spec = LatticeSpec(n_layers=5, **SMALL)
    lat = STLattice(spec)
    # a car overlapping the ego at t = 0
    F, R, on = lattice_inputs(spec, 100.0, [(102.0, 5.0, 5.0)], 95.0)
    r = lat.solve(5.0, 0.0, 5.0, F, R, on)
    assert not r.found and r.status == -2


@pytest.mark.parametrize("courtesy", [False, True])
def test_the_guides_bound_changes_no_plan(courtesy):
    """The DP bounded by its guide's path cost (lattice.py, "Pruning by a bound") returns the unbounded DP's path,
    cost and status bit for bit, on random heavy-traffic scenes with the paper's planner and the courteous one;
    the scenes take both of the bounded DP's outcomes (its best within the bound, and above it: the re-run)."""
    from merge_world.scenes import random_scene
    from st_planner.planner import STPlanner
    cfg = STPlannerConfig(warmup=False, courtesy=courtesy)
    bounded, unbounded = STPlanner(cfg), STPlanner(cfg)
    unbounded.lattice.guide_buckets = 0
    outcomes = []
    solve = bounded.lattice.solve

    def recorded(*args, **kwargs):
        res = solve(*args, **kwargs)
        outcomes.append(("bounded" if res.dp_bound < math.inf else "unbounded") + f", {res.dp_passes} passes")
        return res
    bounded.lattice.solve = recorded
    rng = np.random.default_rng(11)
    for _ in range(300):
        snap = random_scene(rng)
        p, ref = bounded.plan(snap), unbounded.plan(snap)
        assert (p.source, p.feasible, p.cost, p.reason) == (ref.source, ref.feasible, ref.cost, ref.reason)
        assert np.array_equal(p.s, ref.s) and np.array_equal(p.j, ref.j)
        assert (p.lattice_s is None) == (ref.lattice_s is None)
        if ref.lattice_s is not None:
            assert np.array_equal(p.lattice_s, ref.lattice_s)
    print(collections.Counter(outcomes))
    assert outcomes.count("bounded, 2 passes") > 250
    assert outcomes.count("bounded, 3 passes") >= 1


def test_a_negative_weight_turns_the_bound_off():
    """The bound needs step costs >= 0 (a node's cost then only grows along a path): a spec with a negative weight
    runs the DP alone."""
    assert STLattice(LatticeSpec(n_layers=5, **SMALL)).guide_buckets > 0
    lat = STLattice(LatticeSpec(n_layers=5, w4=-1.0, **SMALL))
    assert lat.guide_buckets == 0
    F, R, on = lattice_inputs(lat.spec, 90.0, [(110.0, 5.0, 5.0)], 95.0)
    assert lat.solve(5.0, 0.0, 5.0, F, R, on).dp_passes == 1
