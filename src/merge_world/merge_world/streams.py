"""State kept per tick stream, for a node that follows several streams of world states at once (merge_world.guard's
TickSequence lets a node follow the bridge's ticks and, beside them, any other writer's).

Whatever a node accumulates over an episode (the traffic switch's estimate, the liveness rule's progress lag) must
be kept per stream: a writer beside the bridge that sends a consistent stream of its own (ticks k + 1000, k + 1001
after every real k) would otherwise feed, reset or freeze the state the bridge's ticks are decided with, and so
change the real episode. A tick continues the stream whose last tick of the same episode is the latest before it,
up to ``max_gap`` ticks back (a lost world state does not restart the state); the same tick again gets the same
state; anything else starts a new one (a new episode, a node started mid-episode, another writer). At most
``max_streams`` are kept, the least recently continued going first.
"""
from __future__ import annotations

import collections
from typing import Callable, Generic, TypeVar

T = TypeVar("T")

MAX_STREAMS = 8   # tick streams followed at once (the nodes' TickSequence follows as many)


class PerStream(Generic[T]):
    def __init__(self, new: Callable[[], T], max_gap: int = 5, max_streams: int = MAX_STREAMS):
        self.new, self.max_gap, self.max_streams = new, max_gap, max_streams
        self.states: collections.OrderedDict = collections.OrderedDict()   # (episode, last tick) -> state

    def clear(self) -> None:
        self.states.clear()

    def of(self, episode: int, tick: int) -> tuple[T, bool]:
        """(the state of the stream this tick belongs to, whether the tick was seen before)."""
        key = (episode, tick)
        if key in self.states:
            self.states.move_to_end(key)
            return self.states[key], True
        before = [k for k in self.states if k[0] == episode and 0 < tick - k[1] <= self.max_gap]
        state = self.states.pop(max(before, key=lambda k: k[1])) if before else self.new()
        self.states[key] = state
        while len(self.states) > self.max_streams:
            self.states.popitem(last=False)
        return state, False

    def latest(self) -> T | None:
        """The most recently continued stream's state (None before any)."""
        return next(reversed(self.states.values())) if self.states else None
