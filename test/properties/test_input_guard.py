"""The input guard (merge_world.guard) on generated messages: it never raises, and every message it accepts is one
the nodes can read (lengths agree and suffice, values finite and bounded, vehicles within the sensor range); the
tick sequence drops repeats, backwards ticks and unconfirmed jumps, and takes a jump the stream continues."""
from __future__ import annotations

import math

import pytest

from hypothesis import example, given, settings, strategies as st
from merge_interfaces.msg import JerkCommand, SpeedProfile, VehicleState, WorldState

from merge_world.guard import LIMITS, TickSequence, command_problem, profile_problem, world_state_problem
from merge_world.ros_io import msg_to_snapshot
from merge_world.world import validate_snapshot

floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                   st.floats(min_value=-300.0, max_value=300.0))


@st.composite
def vehicles(draw, vid=None):
    return VehicleState(id=vid or draw(st.sampled_from(["a", "b", "c", "ego", ""])), x=draw(floats), y=draw(floats),
                        s=draw(floats), speed=draw(floats), accel=draw(floats), length=draw(floats))


@st.composite
def world_states(draw):
    msg = WorldState(episode_id=draw(st.integers(0, 5)), tick=draw(st.integers(0, 50)), dt=draw(floats),
                     merge_s=draw(floats), goal_s=draw(floats), sensor_range=draw(floats),
                     conflict_s=draw(st.one_of(st.just(0.0), floats)))
    msg.ego = draw(vehicles("ego"))
    msg.vehicles = draw(st.lists(vehicles(), max_size=6))
    return msg


@settings(max_examples=400, deadline=None)
@given(world_states())
@example(WorldState(dt=0.2, merge_s=-10.0, goal_s=50.0, sensor_range=100.0, conflict_s=0.0,
                    ego=VehicleState(id="ego", s=-20.0, length=5.0)))
def test_an_accepted_world_state_satisfies_the_contract(msg):
    why = world_state_problem(msg)
    if why is not None:
        assert why.split(":")[0] in {"non_finite", "out_of_range", "too_many_vehicles", "outside_sensor_range",
                                     "malformed"}
        return
    snap = msg_to_snapshot(msg)   # the conversion every node does next cannot fail on an accepted message
    validate_snapshot(snap)       # nor the check every core runs on it (conflict_s 0 with merge_s < 0 failed it)
    assert 0 < snap.dt <= LIMITS.max_dt and snap.merge_s < snap.goal_s
    assert snap.conflict_start <= snap.merge_s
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
    assert seq.check(3, 7).startswith("backwards")                   # a tick its stream had
    assert seq.check(3, 2).startswith("unconfirmed_jump")            # before the first one: no stream had it
    assert seq.check(3, 500).startswith("unconfirmed_jump")          # one message far ahead ...
    assert seq.check(3, 9) is None                                   # ... changes nothing: the real ticks go on
    assert seq.check(2, 0) is None                                   # an episode no stream follows starts at 0,
    assert seq.check(3, 10) is None                                  # beside the others, whatever its id
    assert seq.check(4, 0) is None                                   # a new episode starts at tick 0
    assert seq.check(4, 3).startswith("unconfirmed_jump")            # ticks 2 and 3 lost ...
    assert seq.check(4, 4) is None                                   # ... the next one confirms the jump
    assert seq.check(5, 12).startswith("unconfirmed_jump") and seq.check(5, 13) is None
    seq.refuse(5, 14)                                                # tick 14 came broken (NaN) ...
    assert seq.check(5, 15) is None                                  # ... so 15 is no jump
    seq.refuse(5, 90)                                                # a broken message far ahead ...
    assert seq.check(5, 16) is None                                  # ... changes nothing either
    assert seq.check(5, 15).startswith("backwards")                  # a tick a stream had is never acted on again
    assert seq.check(5, 13).startswith("repeated")
    assert seq.check(5, 17) is None


@pytest.mark.parametrize("burst", [1, 2, 3])
def test_a_consistent_fake_stream_never_mutes_the_real_one(burst):
    """An injector that answers every real tick k with copies at k + 50 (a burst of consecutive ones, which
    confirms its own jump) builds a stream of its own: it is followed beside the real one, and every real tick is
    still acted on."""
    seq, real, fake = TickSequence(), [], []
    for k in range(200):
        real.append(seq.check(1, k) is None)
        fake += [seq.check(1, k + 50 + i) is None for i in range(burst)]
    assert all(real)
    seq.check(7, 0)                                                  # a fake new episode ...
    assert seq.check(1, 200) is None                                 # ... does not stop the real one either
    for e in range(100, 120):                                        # nor does a burst of them
        seq.check(e, 0)
    assert seq.check(1, 201) is None


def test_streams_are_bounded_and_the_least_established_goes_first():
    seq = TickSequence(max_streams=3)
    for k in range(10):
        assert seq.check(1, k) is None
    for e in (5, 6, 7, 8):
        assert seq.check(e, 0) is None
    assert len(seq.streams) == 3 and seq.check(1, 10) is None        # the established stream stayed


def test_a_copy_that_overtakes_the_bridges_first_tick_does_not_hold_the_node():
    """DDS orders no two writers' messages: another writer's copy of tick 0 moved far ahead can arrive first."""
    seq = TickSequence()
    assert seq.check(1, 50) is None                                  # the copy, first: trusted for now ...
    assert seq.check(1, 0) is None                                   # ... and the bridge's tick 0 is acted on too
    assert seq.check(1, 1) is None and seq.check(1, 2) is None       # its stream goes on
    assert seq.check(1, 60).startswith("unconfirmed_jump")           # start-up is over: the usual rules
    assert seq.check(1, 1).startswith("backwards")
    assert seq.check(2, 1000).startswith("unconfirmed_jump")         # the next episode: a consistent fake stream's
    assert seq.check(2, 1001) is None                                # two copies overtake the bridge's tick 0 ...
    assert seq.check(2, 0) is None and seq.check(2, 1) is None       # ... which is acted on all the same


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 3), st.integers(0, 20)), max_size=40))
def test_a_message_is_acted_on_only_when_it_continues_a_stream_or_no_stream_of_its_episode_had_the_tick(stream):
    """... or, before any stream has gone on (start-up), comes earlier than every message seen."""
    seq = TickSequence()
    for e, k in stream:
        before = [list(s) for s in seq.streams.values()]
        if seq.check(e, k) is None:
            continues = any(s[0] == e and s[1] == k - 1 for s in before)
            starting = [s for s in before if s[0] == e] or before
            earliest = all(s[2] == 1 and (e, k) < (s[0], s[1]) for s in starting)
            assert continues or earliest or not any(s[5] <= k <= s[1] for s in before if s[0] == e), (e, k, before)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 40), st.integers(0, 2), st.integers(0, 90)), max_size=30))
def test_every_real_tick_is_acted_on_whatever_else_arrives(noise):
    """The bridge's ticks 0..40 of episode 1, with other messages (any episode 0..2, any tick) in between, and one
    before its first tick: every real (episode, tick) is acted on, by the real message or by an identical copy
    before it. (Not covered: a stream of its own, two consecutive ticks, that a writer completes before the bridge's
    first tick reaches the node.)"""
    seq, acted = TickSequence(), set()
    at = {}
    for pos, e, k in noise:
        if pos > 0 or not at.get(0):
            at.setdefault(pos, []).append((e, k))
    for k in range(41):
        for e2, k2 in at.get(k, []):
            if seq.check(e2, k2) is None:
                acted.add((e2, k2))
        if seq.check(1, k) is None:
            acted.add((1, k))
    assert {(1, k) for k in range(41)} <= acted


@settings(max_examples=200, deadline=None)
@given(world_states(), st.text(max_size=40))
def test_the_key_read_from_the_bytes_is_the_messages(msg, frame_id):
    """world_state_key reads (episode_id, tick) from the CDR bytes as deserialization would, whatever the frame id."""
    from rclpy.serialization import serialize_message
    from merge_world.guard import world_state_key
    msg.header.frame_id = frame_id
    assert world_state_key(serialize_message(msg)) == (msg.episode_id, msg.tick)
    assert world_state_key(b"\x00\x01\x00\x00" + b"\xff" * 8) is None
