
import numpy as np
import pytest

from merge_world.world import EgoPath
from st_planner.config import STPlannerConfig
from merge_world.kinematics import EgoLimits, ego_step
from merge_world.prediction import predict_obstacles, rollout_world, step_world
from merge_world.vehicle import PAPER_MODEL, load_vehicle_model
from merge_world.scenes import make_snapshot


def test_the_shipped_vehicle_model_is_the_papers_and_the_planner_takes_it():
    model = load_vehicle_model()
    assert model == PAPER_MODEL
    c = STPlannerConfig.from_dict({"warmup": False}, model)
    assert (c.v_min, c.v_max, c.a_min, c.a_max, c.j_min, c.j_max) == (0.0, 30.0, -6.0, 4.5, -5.0, 5.0)
    assert c.prediction == model.prediction


def test_config_paper_values():
    c = STPlannerConfig(warmup=False)
    assert (c.n_steps, c.n_layers, c.n_cells, c.n_ticks) == (17, 18, 3001, 25)
    assert c.t_max == pytest.approx(5.1)
    assert (c.w1, c.w2, c.w3, c.w4, c.w5, c.v_star, c.d_c) == (1e7, 10, 0.5, 10, 10, 30, 5)


def test_config_from_dict():
    c = STPlannerConfig.from_dict({"ds": 0.1, "warmup": False, "qp_max_iter": 100})
    assert c.ds == 0.1 and c.qp_max_iter == 100
    with pytest.raises(ValueError, match="bogus"):
        STPlannerConfig.from_dict({"bogus": 1})
    with pytest.raises(ValueError, match="ds"):
        STPlannerConfig.from_dict({"ds": -1.0})
    with pytest.raises(ValueError, match="horizon"):
        STPlannerConfig.from_dict({"horizon": float("nan")})
    with pytest.raises(ValueError, match="a_min"):   # the limits are the vehicle model's, not planner keys
        STPlannerConfig.from_dict({"a_min": 1.0})
    with pytest.raises(ValueError, match="warmup"):
        STPlannerConfig.from_dict({"warmup": 1})
    with pytest.raises(ValueError, match="qp_max_iter"):
        STPlannerConfig.from_dict({"qp_max_iter": 1.5})


@pytest.mark.parametrize("s,v,a,u,exp", [
    (0.0, 10.0, 0.0, 1.0, (10.0 * 0.2 + 0.04 * 0.2, 10.04, 0.2, 1.0)),       # plain
    (0.0, 10.0, 0.0, 100.0, (0.0 + (10.0 + 0.2) * 0.2, 10.2, 1.0, 5.0)),     # jerk clipped to 5
    (0.0, 10.0, 4.4, 5.0, (0.0 + (10.0 + 0.9) * 0.2, 10.9, 4.5, 0.5)),       # accel clipped to 4.5
    (0.0, 10.0, -5.9, -5.0, (0.0 + (10.0 - 1.2) * 0.2, 8.8, -6.0, -0.5)),    # accel clipped to -6
    (5.0, 0.5, -6.0, -5.0, (5.0, 0.0, -2.5, 17.5)),                          # speed clipped at 0
    (0.0, 29.9, 2.0, 0.0, (0.0 + 30.0 * 0.2, 30.0, 0.5, -7.5)),              # speed clipped at 30
])
def test_ego_step_clipping(s, v, a, u, exp):
    got = ego_step(s, v, a, u, 0.2, EgoLimits())
    assert got == pytest.approx(exp, abs=1e-12)


def test_prediction_keeps_speed_and_never_accelerates():
    snap = make_snapshot(ego_s=0.0, cars=[(100.0, 10.0), (200.0, 5.0), (160.0, 20.0)])
    t = np.arange(0, 5.11, 0.1)
    S, V, L = predict_obstacles(snap, t)
    assert S.shape == V.shape == (3, t.size)
    assert np.all(np.diff(V, axis=1) <= 1e-12)         # never accelerates
    assert np.all(V >= 0)
    # the lone car at 100 m (its leader is 60 m ahead, slower but far away at first) keeps 10 m/s initially
    i = [o.s for o in snap.others].index(100.0)
    assert V[i, 0] == 10.0 and S[i, 10] == pytest.approx(110.0)


def test_prediction_decelerates_behind_slower_leader():
    # gap 5 m < 15 * 1 s + 2 m and faster than the leader: brakes at 4 m/s^2 at once
    snap = make_snapshot(cars=[(200.0, 5.0), (190.0, 15.0)])
    idx = {o.s: n for n, o in enumerate(snap.others)}
    S, V, _ = predict_obstacles(snap, [0.0, 0.1, 0.2])
    assert V[idx[190.0], 1] == pytest.approx(15.0 - 0.4)
    assert V[idx[190.0], 2] == pytest.approx(15.0 - 0.8)
    # gap 19 m > 17 m: no reaction at first, then braking down to (never below) the leader's speed
    snap = make_snapshot(cars=[(200.0, 5.0), (176.0, 15.0)])
    idx = {o.s: n for n, o in enumerate(snap.others)}
    t = np.arange(0, 5.01, 0.1)
    S, V, _ = predict_obstacles(snap, t)
    f, ld = idx[176.0], idx[200.0]
    assert V[f, 1] == 15.0
    assert np.all(np.diff(V[f]) >= -0.4 - 1e-12)
    assert V[f, -1] == pytest.approx(5.0) and V[f].min() >= 5.0 - 1e-12
    assert np.all(V[ld] == 5.0)
    assert np.all((S[ld] - 5.0) - S[f] > 0)             # it never runs into its leader here
    # a leader far ahead: no reaction
    _, V2, _ = predict_obstacles(make_snapshot(cars=[(300.0, 5.0), (190.0, 15.0)]), [0.0, 0.1])
    assert V2[0, 1] == 15.0


def test_prediction_needed_decel_smaller_than_cap():
    snap = make_snapshot(cars=[(200.0, 10.0), (195.0, 10.2)])
    _, V, _ = predict_obstacles(snap, [0.1])
    assert V[0, 0] == pytest.approx(10.0)               # needed 2 m/s^2 < 4: matches the leader in one step


def test_prediction_deterministic_and_consistent_with_step_world():
    snap = make_snapshot(ego_s=50.0, ego_v=12.0, cars=[(150.0, 12.0), (170.0, 8.0), (140.0, 14.0)])
    a = predict_obstacles(snap, np.arange(0, 2.01, 0.2))
    b = predict_obstacles(snap, np.arange(0, 2.01, 0.2))
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    w = snap
    for k in range(10):
        w = step_world(w, 1.0)
        assert w.tick == k + 1 and w.time == pytest.approx(0.2 * (k + 1))
        got = sorted(o.s for o in w.others)
        assert got == pytest.approx(sorted(a[0][:, k + 1]), abs=1e-9)


def test_step_world_ego_and_path():
    path = EgoPath(np.array([0.0, 300.0]), np.array([-161.5, 138.5]), np.array([-20.0, 10.0]))
    snap = make_snapshot(ego_s=10.0, ego_v=10.0, ego_a=0.0)
    from dataclasses import replace
    snap = replace(snap, path=path)
    w = step_world(snap, 2.0)
    s1, v1, a1, _ = ego_step(10.0, 10.0, 0.0, 2.0, 0.2)
    assert (w.ego.s, w.ego.speed, w.ego.accel) == pytest.approx((s1, v1, a1))
    assert (w.ego.x, w.ego.y) == pytest.approx(path.xy(s1))


def test_rollout_world_puts_the_cars_on_the_planners_prediction_grid():
    snap = make_snapshot(ego_s=50.0, ego_v=12.0, cars=[(150.0, 12.0), (170.0, 8.0), (160.0, 14.0)])
    S, V, _ = predict_obstacles(snap, np.arange(6) * 0.2)
    states, commands, applied, stopped = rollout_world(snap, 5, lambda i, x: [1.0, -2.0, 0.5, 0.0, 3.0][i])
    assert not stopped and len(states) == 6 and commands == [1.0, -2.0, 0.5, 0.0, 3.0]
    by_id = {o.id: k for k, o in enumerate(snap.others)}
    for i, x in enumerate(states):
        assert [o.s for o in x.others] == sorted(o.s for o in x.others)
        for o in x.others:   # exactly the values the planner predicts from x_0 (no re-integration drift)
            assert (o.s, o.speed) == (S[by_id[o.id], i], V[by_id[o.id], i])
    e = snap.ego
    for i, u in enumerate(commands):   # the ego: the bridge's integration, tick by tick
        s1, v1, a1, j1 = ego_step(e.s, e.speed, e.accel, u, 0.2)
        assert (states[i + 1].ego.s, states[i + 1].ego.speed, applied[i]) == (s1, v1, j1)
        e = states[i + 1].ego
    one = step_world(snap, 1.0)
    assert [(o.id, o.s) for o in one.others] == [(o.id, o.s) for o in states[1].others]


def test_rollout_world_stops_at_the_first_state_stop_when_flags():
    snap = make_snapshot(ego_s=50.0, ego_v=12.0, cars=[(150.0, 12.0)])
    states, commands, _, stopped = rollout_world(snap, 5, lambda i, x: 0.0, stop_when=lambda x: x.tick == 2)
    assert stopped and len(states) == 3 and len(commands) == 2 and states[-1].tick == 2


def test_vehicle_of_floats_is_the_constructed_vehicle():
    from dataclasses import FrozenInstanceError
    from merge_world.world import VehicleState
    args = ("car_3", 12.5, -1.0, 140.25, 13.0, -0.5, 4.5)
    fast, built = VehicleState.of_floats(*args), VehicleState(*args)
    assert fast == built and hash(fast) == hash(built) and repr(fast) == repr(built)
    with pytest.raises(FrozenInstanceError):
        fast.s = 0.0
    snap = make_snapshot(ego_s=50.0, ego_v=12.0, cars=[(150.0, 12.0), (160.0, 14.0)])
    for x in rollout_world(snap, 3, lambda i, x: 0.0)[0][1:]:   # the rollout's cars carry plain floats
        assert all(type(getattr(o, f)) is float for o in x.others for f in ("x", "y", "s", "speed", "accel"))
