"""Per-stream state (merge_world.guard.TickSequence, ros_io.WorldInput.stream_state): what a node accumulates over an
episode (the traffic switch's estimate, the liveness lag) lives with the tick stream the guard follows, so a writer
beside the bridge can neither feed, reset nor evict the state the bridge's ticks are decided with."""
from __future__ import annotations

from types import SimpleNamespace

from merge_interfaces.msg import VehicleState, WorldState
from rclpy.serialization import serialize_message

from merge_world.guard import Drops, TickSequence
from merge_world.ros_io import WorldInput


def test_the_real_streams_state_survives_a_burst_of_fake_streams():
    """Eight two-tick fake streams, each a stream the guard follows for a while: the state goes with the stream the
    guard lets go (the least continued), never with the bridge's."""
    seq = TickSequence()
    real = [seq.accept(1, k) for k in range(6)]
    assert all(s is real[0] for s in real)
    real[0]["lag"] = 1.5
    for i in range(8):
        for tick in (1000 + 10 * i, 1001 + 10 * i):
            if seq.problem(1, tick) is None:
                seq.accept(1, tick)["lag"] = 99.0
            else:
                seq.refuse(1, tick)
    assert seq.problem(1, 6) is None and seq.accept(1, 6) is real[0] and real[0]["lag"] == 1.5


def test_at_an_episode_start_the_bridges_young_stream_outlives_the_last_episodes_dead_ones():
    """A fake stream that lags (its writer skips ticks) leaves a dead fragment at every skip. In the previous
    episode those grew longer than the bridge's new stream is in its first ticks; they are let go first, as dead,
    and the bridge's ticks keep one state (the adversary test's flake of 2026-12-18: the traffic switch's estimate
    restarted, and a policy tick went to ST)."""
    seq = TickSequence()
    for k in range(105):                                      # episode 1, its fake stream broken every 5 ticks
        seq.check(1, k)
        fake = 1000 + k + 2 * (k // 5)
        seq.check(1, fake)
        seq.check(1, fake + 1)
    real = seq.accept(2, 0) if seq.problem(2, 0) is None else None
    assert real is not None
    for k in range(1, 20):                                    # episode 2, with its own fake stream beside
        for tick in (k + 1000, k + 1001):
            if seq.check(2, tick) is None:
                pass
        assert seq.problem(2, k) is None and seq.accept(2, k) is real


def test_a_fake_jump_a_few_ticks_ahead_gets_a_state_of_its_own():
    seq = TickSequence()
    real = [seq.accept(1, k) for k in range(6)][0]
    assert seq.check(1, 7).startswith("unconfirmed_jump")    # another writer, two ticks ahead of the bridge ...
    assert seq.problem(1, 8) is None                          # ... confirms its own jump
    fake = seq.accept(1, 8)
    assert fake is not real
    for k in (6, 7, 8):                                       # the bridge's ticks go on with their own state
        assert seq.problem(1, k) is None and seq.accept(1, k) is real


def test_a_lost_world_state_behind_a_fake_stream_does_not_mute_the_episode():
    """The bridge's tick 6 is lost at a node while a fake stream runs at ticks k + 1000: tick 7 is a jump (no stream
    had it), tick 8 confirms it, and the bridge's ticks are acted on again (in a stream, and so a state, of its
    own: what was accumulated before the loss is not carried over a gap)."""
    seq = TickSequence()
    for k in range(6):
        assert seq.check(1, k) is None
        seq.check(1, k + 1000)
        seq.check(1, k + 1001)
    assert seq.check(1, 7).startswith("unconfirmed_jump")
    assert all(seq.check(1, k) is None for k in range(8, 20))


def test_one_message_with_an_episode_id_far_ahead_does_not_mute_the_next_episodes():
    seq = TickSequence()
    for k in range(5):
        seq.check(1, k)
    assert seq.check(1000, 0) is None                         # a writer's episode 1000: a stream beside
    for episode in (2, 3):                                    # the bridge's next episodes are acted on, every tick
        assert all(seq.check(episode, k) is None for k in range(10))


def world_bytes(episode: int, tick: int) -> bytes:
    return serialize_message(WorldState(episode_id=episode, tick=tick, merge_s=160.0, goal_s=210.0, dt=0.2,
                                        sensor_range=200.0, ego=VehicleState(id="ego", length=5.0, speed=10.0)))


def test_a_node_reads_the_state_of_the_stream_each_world_state_belongs_to():
    """What the supervisor (the liveness lag) and the policy node (the switch's estimate) do on every world state."""
    node = SimpleNamespace(get_logger=lambda: SimpleNamespace(warning=lambda *a, **k: None))
    world = WorldInput(node, Drops())
    seen = []
    for k in range(4):                                        # the bridge's ticks, each followed by a fake stream's
        for tick in (k, k + 1000, k + 1001):
            if world.take(world_bytes(1, tick)) is not None:
                counter = world.stream_state("counter", list)
                counter.append(tick)
                seen.append((tick, counter))
    real = [c for tick, c in seen if tick < 1000]
    assert all(c is real[0] for c in real) and real[0] == [0, 1, 2, 3]
    assert world.take(world_bytes(2, 0)) is not None and world.stream_state("counter", list) == []   # a new episode


def test_a_valid_copy_of_a_tick_that_came_broken_is_backwards_once_the_stream_went_on():
    """Ticks 1-4 came broken (NaN: refused after the sequence had no objection), 5 continues them: the stream has
    had ticks 1-5, so a valid tick 2 later is backwards, not a stream of its own (test/faults/test_bad_messages.py)."""
    seq = TickSequence()
    assert seq.check(7, 0) is None
    for k in range(1, 5):
        assert seq.problem(7, k) is None
        seq.refuse(7, k)
    assert seq.check(7, 5) is None
    assert seq.check(7, 2).startswith("backwards")
