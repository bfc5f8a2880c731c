"""The input guard (merge_world.guard) on generated messages: it never raises, and every message it accepts is one
the nodes can read (lengths agree and suffice, values finite and bounded, vehicles within the sensor range); the
tick sequence drops repeats, backwards ticks and unconfirmed jumps, and takes a jump the stream continues."""
from __future__ import annotations

import math

from hypothesis import given, settings, strategies as st
from merge_interfaces.msg import JerkCommand, SpeedProfile, VehicleState, WorldState

from merge_world.guard import LIMITS, TickSequence, command_problem, profile_problem, world_state_problem
from merge_world.ros_io import msg_to_snapshot

floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                   st.floats(min_value=-300.0, max_value=300.0))


@st.composite
def vehicles(draw, vid=None):
    return VehicleState(id=vid or draw(st.sampled_from(["a", "b", "c", "ego", ""])), x=draw(floats), y=draw(floats),
                        s=draw(floats), speed=draw(floats), accel=draw(floats), length=draw(floats))


@st.composite
def world_states(draw):
    msg = WorldState(episode_id=draw(st.integers(0, 5)), tick=draw(st.integers(0, 50)), dt=draw(floats),
                     merge_s=draw(floats), goal_s=draw(floats), sensor_range=draw(floats))
    msg.ego = draw(vehicles("ego"))
    msg.vehicles = draw(st.lists(vehicles(), max_size=6))
    return msg


@settings(max_examples=400, deadline=None)
@given(world_states())
def test_an_accepted_world_state_satisfies_the_contract(msg):
    why = world_state_problem(msg)
    if why is not None:
        assert why.split(":")[0] in {"non_finite", "out_of_range", "too_many_vehicles", "outside_sensor_range",
                                     "malformed"}
        return
    snap = msg_to_snapshot(msg)   # the conversion every node does next cannot fail on an accepted message
    assert 0 < snap.dt <= LIMITS.max_dt and snap.merge_s < snap.goal_s
    for v in (snap.ego, *snap.others):
        assert all(math.isfinite(x) for x in (v.x, v.y, v.s, v.speed, v.accel, v.length)) and v.speed >= 0
    for v in snap.others:
        assert math.hypot(v.x - snap.ego.x, v.y - snap.ego.y) <= snap.sensor_range + LIMITS.sensor_margin


def test_ten_thousand_vehicles_are_not_a_world():
    msg = WorldState(dt=0.2, merge_s=161.0, goal_s=211.0, sensor_range=125.0)
    msg.ego = VehicleState(id="ego", length=5.0)
    msg.vehicles = [VehicleState(id=str(i), x=float(i % 100), length=5.0) for i in range(10_000)]
    assert world_state_problem(msg).startswith("too_many_vehicles")


samples = st.lists(floats, max_size=12)


@st.composite
def profiles(draw):
    n = draw(st.integers(0, 10))
    same = draw(st.booleans())
    arr = (lambda: draw(st.lists(floats, min_size=n, max_size=n))) if same else (lambda: draw(samples))
    msg = SpeedProfile(jerk_command=draw(floats))
    msg.t = sorted(draw(st.lists(st.floats(0.0, 10.0), min_size=n, max_size=n, unique=True))) if same else arr()
    msg.s, msg.v, msg.a, msg.j = arr(), arr(), arr(), arr()
    return msg


@settings(max_examples=400, deadline=None)
@given(profiles(), st.integers(1, 8))
def test_an_accepted_profile_has_what_its_reader_indexes(msg, need):
    if profile_problem(msg, need) is not None:
        return
    n = len(msg.t)
    assert n >= need and len(msg.s) == len(msg.v) == len(msg.a) == len(msg.j) == n
    assert msg.t[0] == 0.0 and all(b > a for a, b in zip(msg.t, msg.t[1:]))
    assert all(math.isfinite(x) for x in (*msg.s, *msg.j, msg.jerk_command))
    assert all(abs(j) <= LIMITS.max_jerk for j in msg.j)


@given(floats)
def test_a_command_is_finite_or_dropped(jerk):
    assert (command_problem(JerkCommand(jerk=jerk)) is None) == math.isfinite(jerk)


def test_the_tick_sequence():
    seq = TickSequence()
    assert seq.check(3, 7) is None                                   # the first message: a node started mid-episode
    assert seq.check(3, 8) is None
    assert seq.check(3, 8).startswith("repeated")
    assert seq.check(3, 2).startswith("backwards")
    assert seq.check(3, 500).startswith("unconfirmed_jump")          # one message far ahead ...
    assert seq.check(3, 9) is None                                   # ... changes nothing: the real ticks go on
    assert seq.check(2, 0).startswith("backwards")                   # an older episode
    assert seq.check(4, 0) is None                                   # a new episode starts at tick 0
    assert seq.check(4, 3).startswith("unconfirmed_jump")            # ticks 2 and 3 lost ...
    assert seq.check(4, 4) is None                                   # ... the next one confirms the jump
    assert seq.check(5, 12).startswith("unconfirmed_jump") and seq.check(5, 13) is None
    seq.unusable(5, 14)                                              # tick 14 came broken (NaN) ...
    assert seq.check(5, 15) is None                                  # ... so 15 is no jump
    seq.unusable(5, 90)                                              # a broken message far ahead ...
    assert seq.check(5, 16) is None                                  # ... changes nothing either


def test_a_consistent_fake_stream_never_mutes_the_real_one():
    """An injector that answers every real tick k with a copy at k + 50 builds a stream of its own: it is
    followed too, and every real tick is still acted on."""
    seq, real = TickSequence(), []
    for k in range(200):
        real.append(seq.check(1, k) is None)
        seq.check(1, k + 50)
    assert all(real)
    seq.check(7, 0)                                                  # a fake new episode ...
    assert seq.check(1, 200) is None                                 # ... does not stop the real one either


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 3), st.integers(0, 20)), max_size=40))
def test_accepted_ticks_only_go_forward_in_their_episode(stream):
    seq, accepted = TickSequence(), []
    for e, k in stream:
        if seq.check(e, k) is None:
            accepted.append((e, k))
    assert len(accepted) == len(set(accepted))                       # no tick acted on twice
    for e in {e for e, _ in accepted}:                               # and in each episode, only forward
        ticks = [k for ep, k in accepted if ep == e]
        assert ticks == sorted(ticks)


@settings(max_examples=200, deadline=None)
@given(world_states(), st.text(max_size=40))
def test_the_key_read_from_the_bytes_is_the_messages(msg, frame_id):
    """world_state_key reads (episode_id, tick) from the CDR bytes as deserialization would, whatever the frame id."""
    from rclpy.serialization import serialize_message
    from merge_world.guard import world_state_key
    msg.header.frame_id = frame_id
    assert world_state_key(serialize_message(msg)) == (msg.episode_id, msg.tick)
    assert world_state_key(b"\x00\x01\x00\x00" + b"\xff" * 8) is None
