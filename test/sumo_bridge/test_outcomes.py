"""Episode outcomes (crash, merge, timeout) and the path coordinate s shared by the ego and the highway cars."""
from __future__ import annotations

import math

import pytest

from gap_planner.gap_seeking import gap_seeking_jerk
from sumo_bridge.simulation import EGO, Outcome
from sumo_helpers import highway_ids

_HW_OUT, _RAMP = "hw_out_0", "ramp_0"


def _ego_collisions(ls):
    return [c for c in ls.simulation.getCollisions() if EGO in (c.collider, c.victim)]


# ----------------------------------------------------------------------------- crash
@pytest.mark.parametrize("traffic, seed", [("heavy", 0), ("fast", 1)])
def test_full_speed_into_traffic_crashes(sim, ls, traffic, seed):
    snap = sim.reset(traffic, seed)
    ticks = 0
    while True:
        prev = snap
        res = sim.step(100.0)
        snap, ticks = res.snapshot, ticks + 1
        if res.outcome != Outcome.RUNNING:
            break
        assert not _ego_collisions(ls), f"SUMO saw the ego collide at tick {ticks} but the episode runs on"
        assert ticks < 500
    assert res.outcome == Outcome.CRASHED and res.done
    hits = _ego_collisions(ls)
    assert hits, "CRASHED without SUMO reporting a collision involving the ego"
    assert EGO not in ls.vehicle.getIDList()   # --collision.action remove
    m = sim.metrics
    assert m.outcome == Outcome.CRASHED and m.ticks == ticks and math.isnan(m.time_to_merge)
    # the crash happens where the ramp meets the highway, not somewhere arbitrary
    assert sim.geometry.merge_s - 10.0 < snap.ego.s < sim.geometry.goal_s
    assert snap.ego.s == pytest.approx(prev.ego.s + snap.ego.speed * snap.dt)
    assert snap.others == () and snap.tick == ticks
    with pytest.raises(RuntimeError):
        sim.step(0.0)


def test_highway_collision_without_the_ego_keeps_running(sim, ls):
    """Two highway cars collide far upstream while the ego stands on the ramp: not the ego's crash."""
    sim.reset("heavy", 3)
    cars = sorted(highway_ids(ls), key=lambda v: ls.vehicle.getPosition(v)[0])
    xs = [ls.vehicle.getPosition(v)[0] for v in cars]
    i = next(k for k, x in enumerate(xs) if -480.0 < x < -350.0)
    follower, leader = cars[i], cars[i + 1]
    ls.vehicle.setSpeedMode(follower, 0)   # no safe-speed check: rear-end the leader
    ls.vehicle.setSpeed(follower, 30.0)
    collisions, outcomes = [], []
    while True:
        res = sim.step(-5.0)
        collisions.extend(ls.simulation.getCollisions())
        outcomes.append(res.outcome)
        if res.done:
            break
    pair = [c for c in collisions if {c.collider, c.victim} == {follower, leader}]
    assert pair, f"the staged collision did not happen: {collisions}"
    assert not [c for c in collisions if EGO in (c.collider, c.victim)]
    assert outcomes[:-1] == [Outcome.RUNNING] * (len(outcomes) - 1)
    assert res.outcome == Outcome.TIMED_OUT and res.snapshot.tick == 500
    assert sim.metrics.outcome == Outcome.TIMED_OUT
    assert follower not in ls.vehicle.getIDList() and leader not in ls.vehicle.getIDList()


# ----------------------------------------------------------------------------- merge
def test_goal_geometry(sim, ls):
    sim.reset("heavy", 0)
    g = sim.geometry
    assert sim.params.merge_distance == 50.0
    assert g.goal_s == pytest.approx(g.junction_s + 50.0)
    assert g.junction_s == pytest.approx(ls.lane.getLength(_RAMP) + ls.lane.getLength(":merge_0_0"))
    assert g.merge_s < g.junction_s
    assert g.hw_in_x1 < g.hw_out_x0 and g.hw_out_x0 + 50.0 < g.hw_out_x1
    # a highway car at the start of hw_out has the junction's s
    assert g.s_offset + g.hw_out_x0 == pytest.approx(g.junction_s)


def _gap_seeking_episode(sim, ls, traffic: str, seed: int):
    """Run the gap-seeking controller; returns (results, SUMO lane and lane position of the ego per tick)."""
    snap = sim.reset(traffic, seed)
    results, lanes = [], [(ls.vehicle.getLaneID(EGO), ls.vehicle.getLanePosition(EGO))]
    while True:
        res = sim.step(gap_seeking_jerk(snap))
        results.append(res)
        if res.outcome != Outcome.CRASHED:
            lanes.append((ls.vehicle.getLaneID(EGO), ls.vehicle.getLanePosition(EGO)))
        snap = res.snapshot
        if res.done:
            return results, lanes


@pytest.mark.parametrize("traffic", ["low", "heavy"])
def test_gap_seeking_merges_at_goal(sim, ls, traffic):
    """Merged exactly on the tick the ego's s reaches goal_s (= 50 m along hw_out past the junction, per SUMO)."""
    merged = 0
    for seed in range(6):
        results, lanes = _gap_seeking_episode(sim, ls, traffic, seed)
        g = sim.geometry
        last = results[-1]
        s_track = [r.snapshot.ego.s for r in results]
        if last.outcome != Outcome.MERGED:
            assert max(s_track) < g.goal_s, f"{traffic} seed {seed}: passed goal_s but ended {last.outcome.name}"
            continue
        merged += 1
        assert all(r.outcome == Outcome.RUNNING for r in results[:-1])
        assert all(s < g.goal_s for s in s_track[:-1]) and s_track[-1] >= g.goal_s
        # SUMO agrees: on hw_out, 50 m past its start, crossed on this very tick
        lane, pos = lanes[-1]
        prev_lane, prev_pos = lanes[-2]
        assert lane == _HW_OUT and pos >= 50.0
        assert prev_lane != _HW_OUT or prev_pos < 50.0
        assert last.snapshot.ego.x - g.hw_out_x0 == pytest.approx(pos, abs=1e-6)
        m = sim.metrics
        assert m.outcome == Outcome.MERGED and m.ticks == len(results)
        assert m.time_to_merge == pytest.approx(len(results) * last.snapshot.dt)
        assert m.min_gap > 0.0
        with pytest.raises(RuntimeError):
            sim.step(0.0)
    assert merged >= 1, f"the gap-seeking controller merged in none of 6 {traffic} episodes"


# ----------------------------------------------------------------------------- timeout
def test_stopped_on_ramp_times_out_at_100s(sim, ls):
    sim.reset("heavy", 2)
    assert sim.params.time_limit == 100.0
    for tick in range(1, 501):
        res = sim.step(-5.0)
        assert res.snapshot.tick == tick and res.snapshot.time == pytest.approx(tick * 0.2)
        if tick < 500:
            assert res.outcome == Outcome.RUNNING, f"ended early at tick {tick}: {res.outcome.name}"
    assert res.outcome == Outcome.TIMED_OUT and res.done
    assert res.snapshot.time == pytest.approx(100.0)
    assert res.snapshot.ego.speed == 0.0 and ls.vehicle.getLaneID(EGO) == _RAMP
    m = sim.metrics
    assert m.outcome == Outcome.TIMED_OUT and m.ticks == 500 and math.isnan(m.time_to_merge)
    assert m.as_dict()["outcome"] == "timed_out"
    with pytest.raises(RuntimeError):
        sim.step(-5.0)


# ----------------------------------------------------------------------------- the s coordinate
@pytest.mark.parametrize("traffic", ["low", "heavy"])
def test_s_coordinate_consistent(sim, ls, traffic):
    """On the highway, s differences equal x differences; on the ramp, the route polyline maps s to the ego's (x, y)."""
    highway_checks = ahead = behind = ramp_checks = 0
    worst = 0.0
    for seed in range(6):
        snap = sim.reset(traffic, seed)
        g = sim.geometry
        while True:
            e = snap.ego
            lane = ls.vehicle.getLaneID(EGO)
            assert e.s == pytest.approx(ls.vehicle.getDistance(EGO), abs=1e-9)
            for c in snap.others:
                assert c.s == pytest.approx(g.s_offset + c.x, abs=1e-9)
            if lane == _HW_OUT:
                assert e.s - (g.s_offset + e.x) == pytest.approx(0.0, abs=0.2)
                for c in snap.others:
                    err = abs((e.s - c.s) - (e.x - c.x))
                    worst = max(worst, err)
                    assert err < 0.2, f"seed {seed} tick {snap.tick}: car {c.id} s/x mismatch {err:.3f} m"
                    highway_checks += 1
                    ahead += c.x > e.x
                    behind += c.x < e.x
            else:
                px, py = snap.path.xy(e.s)
                assert math.hypot(px - e.x, py - e.y) < 0.2, f"seed {seed} tick {snap.tick}: path.xy(s) off on {lane}"
                ramp_checks += 1
            res = sim.step(gap_seeking_jerk(snap))
            if res.outcome != Outcome.RUNNING:
                break
            snap = res.snapshot
        if highway_checks >= 50 and ahead and behind:
            break
    assert highway_checks >= 50 and ahead > 0 and behind > 0 and ramp_checks > 20, \
        f"too few checks on the highway ({highway_checks}: {ahead} ahead, {behind} behind; worst {worst:.3f} m)"
