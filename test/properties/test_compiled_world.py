"""The compiled world functions against the plain rules they replaced, bit for bit, on generated scenes: the paper's
observation (two nearest cars ahead and behind by |dx| within the Euclidean sensor range; ties to the earlier car),
Algorithm 1's centre clearance (route_gap over every car), and f-hat's rollout states, whose cars are columns sorted
by s and whose VehicleStates are built only when read."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import example, given, settings, strategies as st

from merge_world.observation import PAPER_SPEC, ObservationSpec, build_observation
from merge_world.prediction import predict_grid, rollout_world
from merge_world.scenes import make_snapshot
from merge_world.vehicle import PAPER_MODEL
from merge_world.world import VehicleState, WorldSnapshot, car_columns, min_centre_clearance, route_gap, \
    validate_snapshot


# --------------------------------------------------------------------------------------- the rules as written plainly
def observation_as_written(snap, spec=PAPER_SPEC):
    e = snap.ego
    obs = np.zeros(spec.size, dtype=np.float32)
    obs[:4] = (e.x / spec.x_scale, e.y / spec.y_scale, e.speed / spec.speed_scale, e.accel / spec.accel_scale)
    r2 = snap.sensor_range ** 2
    ahead, behind = [], []
    for c in snap.others:
        dx = c.x - e.x
        if dx * dx + (c.y - e.y) ** 2 > r2:
            continue
        (ahead if dx > 0 else behind).append((abs(dx), dx, c))
    ahead.sort(key=lambda t: t[0])
    behind.sort(key=lambda t: t[0])
    slots = ahead[:spec.cars_ahead] + [None] * (spec.cars_ahead - len(ahead[:spec.cars_ahead])) \
        + behind[:spec.cars_behind] + [None] * (spec.cars_behind - len(behind[:spec.cars_behind]))
    for k, item in enumerate(slots):
        if item is not None:
            _, dx, c = item
            obs[4 + 4 * k:8 + 4 * k] = (dx / spec.dx_scale, (c.speed - e.speed) / spec.speed_scale,
                                        c.accel / spec.accel_scale, 1.0)
    return obs


def clearance_as_written(snap):
    e, best = snap.ego, math.inf
    for c in snap.others:
        g = route_gap(e.s, e.length, c.s, c.length, snap.merge_s)
        if g < math.inf:
            best = min(best, g + 0.5 * (e.length + c.length))
    return best


def rollout_cars_as_written(x0, n, dt=0.2):
    """Each x_i's VehicleStates as the rollout built them one by one before its cars became columns."""
    pred, n_sub = PAPER_MODEL.prediction, int(round(dt / PAPER_MODEL.prediction.dt))
    others = x0.others
    s0, v0, _, length = x0.arrays()
    S, V = predict_grid(s0, v0, length, n * n_sub, pred.dt, pred.headway, pred.standstill, pred.max_decel)
    x_0 = np.array([o.x for o in others])
    out = []
    for i in range(1, n + 1):
        k = i * n_sub
        s_k, v_k = S[:, k], V[:, k]
        xs, ss, vs = (x_0 + (s_k - s0)).tolist(), s_k.tolist(), v_k.tolist()
        acc = ((v_k - V[:, k - n_sub]) / dt).tolist()
        out.append(tuple(VehicleState.of_floats(others[c].id, xs[c], others[c].y, ss[c], vs[c], acc[c],
                                                others[c].length)
                         for c in np.argsort(s_k, kind="stable").tolist()))
    return out


# --------------------------------------------------------------------------------------------------------- scenes
coord = st.floats(min_value=-200.0, max_value=200.0, allow_nan=False, width=64)
# values on a coarse grid make ties in |dx| and cars exactly on the sensor range's edge common
grid = st.integers(-40, 40).map(lambda i: i * 3.125)


@st.composite
def snapshots(draw):
    n = draw(st.integers(0, 9))
    pick = st.one_of(coord, grid)
    cars = tuple(VehicleState(f"c{i}", draw(pick), draw(st.one_of(st.just(0.0), st.just(-3.2), coord)),
                              draw(st.floats(100.0, 400.0)), draw(st.floats(0.0, 30.0)), draw(st.floats(-6.0, 3.0)),
                              draw(st.sampled_from([4.0, 5.0, 7.5])))
                 for i in range(n))
    ego = VehicleState("ego", draw(pick), draw(st.one_of(st.just(0.0), coord)), draw(st.floats(100.0, 300.0)),
                       draw(st.floats(0.0, 30.0)), draw(st.floats(-6.0, 4.5)), 5.0)
    return WorldSnapshot(time=0.0, tick=0, episode_id=1, merge_s=draw(st.floats(150.0, 250.0)), goal_s=400.0,
                         ego=ego, others=cars, sensor_range=draw(st.sampled_from([125.0, 100.0, 62.5, 125])))


def same_bits(a, b) -> bool:
    return np.asarray(a).tobytes() == np.asarray(b).tobytes()


# ---------------------------------------------------------------------------------------------------------- tests
@settings(max_examples=600, deadline=None)
@given(snapshots())
@example(WorldSnapshot(time=0.0, tick=0, episode_id=1, merge_s=150.0, goal_s=400.0,   # the range's edge, exactly
                       ego=VehicleState("ego", 0.0, 0.0, 120.0, 10.0, 0.0),
                       others=(VehicleState("a", 75.0, 100.0, 200.0, 9.0, 0.0),
                               VehicleState("b", -75.0, -100.0, 90.0, 9.0, 0.0),
                               VehicleState("c", 75.0, -100.0, 200.0, 8.0, 0.0))))
def test_the_observation_is_the_rule_as_written(snap):
    assert same_bits(build_observation(snap), observation_as_written(snap))
    one_each = ObservationSpec(name="one-each", size=12, cars_ahead=1, cars_behind=1)
    assert same_bits(build_observation(snap, one_each), observation_as_written(snap, one_each))


@settings(max_examples=600, deadline=None)
@given(snapshots())
def test_the_centre_clearance_is_the_rule_as_written(snap):
    assert same_bits(min_centre_clearance(snap), clearance_as_written(snap))


@settings(max_examples=200, deadline=None)
@given(snapshots(), st.lists(st.floats(-8.0, 8.0), min_size=5, max_size=5))
def test_rollout_states_are_the_states_built_one_by_one(snap, jerks):
    validate_snapshot(snap)
    states, *_ = rollout_world(snap, 5, lambda i, x: jerks[i])
    for x, cars in zip(states[1:], rollout_cars_as_written(snap, 5)):
        # what the checks read (the columns) before anyone reads the VehicleStates
        assert same_bits(np.array(car_columns(x)).T,
                         np.array([(c.s, c.speed, c.accel, c.length, c.x, c.y) for c in cars]).reshape(-1, 6))
        assert same_bits(build_observation(x), observation_as_written(dataclasses.replace(x, others=cars)))
        assert x.others == cars and all(type(v) is float for c in x.others for v in (c.x, c.y, c.length))
        assert x == dataclasses.replace(x, others=cars)


@given(snapshots())
def test_the_columns_validation_keeps_are_the_cars_as_they_are(snap):
    """validate_snapshot keeps the rows it checked as the car columns: the same bits as columns built from the
    VehicleStates of a copy that was never validated, read-only."""
    checked = dataclasses.replace(snap)
    validate_snapshot(checked)
    assert "_cars" in checked.__dict__
    kept, built = car_columns(checked), car_columns(dataclasses.replace(snap))
    assert len(kept) == 6 and all(same_bits(a, b) and a.flags.c_contiguous for a, b in zip(kept, built))
    assert same_bits(np.array(kept).T, np.array([(c.s, c.speed, c.accel, c.length, c.x, c.y)
                                                 for c in snap.others]).reshape(-1, 6))
    with pytest.raises(ValueError, match="read-only"):
        kept[0][...] = 0.0


def test_a_predicted_state_reads_as_any_snapshot():
    """A rollout state's cars appear when read, and the snapshot copies, compares and pickles as any other."""
    import pickle
    x0 = make_snapshot(ego_s=100.0, ego_v=12.0, cars=[(160.0, 7.0), (150.0, 7.0), (175.0, 9.0)])
    validate_snapshot(x0)
    x3 = rollout_world(x0, 3, lambda i, x: 1.0)[0][3]
    assert "others" not in x3.__dict__                   # not built by the rollout itself
    back = pickle.loads(pickle.dumps(x3))
    assert [c.id for c in x3.others] == [c.id for c in x0.others]    # sorted by s, as x_0's were
    assert back == x3 and back.others == x3.others
    assert dataclasses.replace(x3, tick=7).others == x3.others
    s, v, a, length = x3.arrays()
    s[:] = -1.0                                          # a caller's copy: the state's columns are untouched
    assert x3.arrays()[0][0] != -1.0
    for snap in (x0, x3):                                # and the cached columns cannot be written
        with pytest.raises(ValueError, match="read-only"):
            car_columns(snap)[0][0] = 0.0


def test_a_spec_without_room_for_its_cars_is_refused_before_the_kernel_writes():
    """The kernel writes 4 + 4 * (ahead + behind) floats: a spec that skipped ObservationSpec's check (an object of
    its own, or fields edited after the check) is refused with its reason, not written past the end."""
    import types
    snap = make_snapshot(ego_s=100.0, ego_v=12.0, cars=[(160.0, 7.0), (150.0, 7.0), (120.0, 9.0)])
    small = types.SimpleNamespace(**{**PAPER_SPEC.as_dict(), "size": 4})
    with pytest.raises(ValueError, match="no room"):
        build_observation(snap, small)
    with pytest.raises(ValueError, match="integers"):
        build_observation(snap, types.SimpleNamespace(**{**PAPER_SPEC.as_dict(), "cars_ahead": 2.5}))
    with pytest.raises(ValueError, match="integers"):
        ObservationSpec(cars_ahead=2.5)


class _FloatLike:
    def __float__(self) -> float:
        return 1.5


class _Text(str):
    pass


@pytest.mark.parametrize("value", ["1.5", _Text("1.5"), np.str_("1.5"), np.bytes_(b"1.5"), True, np.bool_(True),
                                   np.array(1.5), np.array([1.5]), _FloatLike(), 1.5 + 0j, np.complex128(1.5),
                                   __import__("decimal").Decimal("1.5"), None, 10 ** 400],
                         ids=lambda v: type(v).__name__)
def test_a_value_that_is_not_a_finite_real_number_is_refused_naming_the_field(value):
    """numpy would read every one of these as a float (or drop its imaginary part): the snapshot check takes only
    plain numbers on its fast path, and the per-vehicle checks name the field of anything else."""
    snap = make_snapshot(ego_s=100.0, cars=[(160.0, 7.0)])
    odd = dataclasses.replace(snap, others=(dataclasses.replace(snap.others[0], x=value),))
    with pytest.raises(ValueError, match="field 'x'"):
        validate_snapshot(odd)


@pytest.mark.parametrize("value", [__import__("fractions").Fraction(3, 2), np.float32(1.5), np.int64(2), 2 ** 64 + 1])
def test_a_real_number_of_another_type_passes_and_its_columns_are_the_floats(value):
    snap = make_snapshot(ego_s=100.0, cars=[(160.0, 7.0)])
    other = dataclasses.replace(snap, others=(dataclasses.replace(snap.others[0], x=value),))
    validate_snapshot(other)
    assert car_columns(other)[4][0] == float(value)


def test_huge_finite_values_pass_without_a_floating_point_warning_and_infinities_are_named():
    snap = make_snapshot(ego_s=100.0, cars=[(160.0, 7.0), (170.0, 7.0)])
    huge = dataclasses.replace(snap, others=tuple(dataclasses.replace(c, x=1e308, y=1e308) for c in snap.others))
    bad = dataclasses.replace(snap, others=(dataclasses.replace(snap.others[0], x=math.inf),
                                            dataclasses.replace(snap.others[1], x=-math.inf)))
    with np.errstate(all="raise"):
        validate_snapshot(huge)   # the sum overflows: the per-vehicle checks take it, and pass it
        with pytest.raises(ValueError, match="field 'x' .* is not finite"):
            validate_snapshot(bad)


@pytest.mark.parametrize("cars", [0, 1, 2])
def test_the_kept_columns_cannot_be_made_writable(cars):
    snap = make_snapshot(ego_s=100.0, cars=[(160.0 + 10 * k, 7.0) for k in range(cars)])
    validate_snapshot(snap)
    for column in car_columns(snap):
        with pytest.raises(ValueError):
            column.flags.writeable = True
