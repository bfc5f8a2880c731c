"""Per-stream state (merge_world.streams): what a node accumulates over an episode is kept per tick stream, so a
writer beside the bridge cannot feed, reset or freeze the state the bridge's ticks are decided with."""
from __future__ import annotations

from types import SimpleNamespace

from merge_world.streams import PerStream


def test_a_stream_continues_across_lost_ticks_and_the_same_tick_is_seen_once():
    s = PerStream(list, max_gap=5)
    first, seen = s.of(1, 0)
    assert not seen
    assert s.of(1, 1) == (first, False)
    assert s.of(1, 1) == (first, True)          # the same tick again
    assert s.of(1, 4)[0] is first               # ticks 2 and 3 lost: still the stream
    assert s.of(1, 10)[0] is not first          # 6 ticks on: another stream
    assert s.of(2, 5)[0] is not first           # another episode


def test_a_consistent_fake_stream_beside_the_real_one_gets_a_state_of_its_own():
    s = PerStream(list)
    for k in range(20):                          # the adversary's pattern: k + 1000, k + 1001 after every real k
        real, _ = s.of(7, k)
        real.append(k)
        for fake_tick in (k + 1000, k + 1001):
            fake, seen = s.of(7, fake_tick)
            if not seen:
                fake.append(fake_tick)
    assert s.of(7, 19)[0] == list(range(20))     # the real stream saw its own ticks only


def test_at_most_max_streams_are_kept_the_least_recently_continued_first_out():
    s = PerStream(list, max_streams=3)
    real, _ = s.of(1, 0)
    for e in range(2, 6):                        # a burst of streams of other episodes
        s.of(e, 0)
        real, _ = s.of(1, e - 1)                 # the real one goes on between them
    assert len(s.states) == 3 and s.of(1, 5)[0] is real
    assert s.latest() is real


def test_the_supervisor_keeps_the_liveness_lag_per_tick_stream():
    from merge_supervisor.algorithm1 import ProgressLag
    from merge_supervisor.node import MergeSupervisor
    node = SimpleNamespace(lags=PerStream(ProgressLag))
    lag_of = MergeSupervisor.lag_of.__get__(node)
    real = lag_of(3, 0)
    real.value = 1.5
    fake = lag_of(3, 1000)                       # another writer's stream of the same episode
    fake.value = 99.0
    assert lag_of(3, 1) is real and real.value == 1.5
    assert lag_of(4, 0).value == 0.0             # a new episode starts from 0
