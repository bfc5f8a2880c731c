"""The input guard every node runs on every message before it acts ("never trust an input").

Schema: a message that a node would read out of bounds, or that no honest source sends, is dropped with a reason:
array lengths that disagree or are too short for what the node reads, non-finite values, values outside physical
limits, more vehicles than a sensor reports, vehicles outside the sensor range. Sequencing (``TickSequence``): per
episode the ticks only go forward, one at a time; a repeated or older tick is dropped, and a jump ahead is taken only
when the writer's own publication sequence confirms that the ticks between were lost, not invented. Every drop is
counted per reason (``Drops``) and logged, throttled: no message can raise out of a node's callback.

ROS-free: the checks read message fields by name, so they run on the generated messages and in tests alike.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from .config import check


@dataclass(frozen=True)
class GuardLimits:
    max_vehicles: int = 200            # a sensor within 125 m of one lane sees at most ~50 cars; more is not a world
    sensor_margin: float = 1.0         # m: a listed car may be this much beyond sensor_range (rounding at the edge)
    max_coordinate: float = 1.0e5      # m: |x|, |y|, |s|, merge_s, goal_s
    max_speed: float = 100.0           # m/s, of any vehicle
    max_accel: float = 100.0           # m/s^2, |accel| of any vehicle
    max_length: float = 50.0           # m
    max_dt: float = 1.0                # s, tick length
    max_profile_samples: int = 10_000  # samples of a SpeedProfile
    max_jerk: float = 1.0e3            # m/s^3, |jerk| of a plan's samples (its jerk_command is clipped on use)
    max_world_bytes: int = 256 * 1024  # a serialized WorldState larger than this is dropped unread (200 cars: 13 kB)

    def __post_init__(self) -> None:
        check(self.max_vehicles >= 0 and self.max_profile_samples >= 2, "guard limits must be positive")


LIMITS = GuardLimits()


def _finite(*values) -> bool:
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)


def world_state_problem(msg, limits: GuardLimits = LIMITS, sensed: bool = True) -> str | None:
    """Why a WorldState must not be acted on (reason: detail), or None when it may. ``sensed``: a state the sensor
    reported (the vehicles must lie within its range); False for a predicted one (PlanFromState), whose ego has
    moved on from where the cars were sensed."""
    if not _finite(msg.dt, msg.merge_s, msg.goal_s, msg.sensor_range, msg.conflict_s):
        return "non_finite: dt, merge_s, goal_s, sensor_range or conflict_s"
    if not 0 < msg.dt <= limits.max_dt:
        return f"out_of_range: dt {msg.dt!r}"
    if not (0 < msg.sensor_range <= limits.max_coordinate and abs(msg.merge_s) <= limits.max_coordinate and
            abs(msg.goal_s) <= limits.max_coordinate and msg.merge_s < msg.goal_s):
        return "out_of_range: sensor_range, merge_s or goal_s"
    if msg.conflict_s != 0 and not 0 < msg.conflict_s <= msg.merge_s:
        return f"out_of_range: conflict_s {msg.conflict_s!r} (0, or a path coordinate up to merge_s)"
    if len(msg.vehicles) > limits.max_vehicles:
        return f"too_many_vehicles: {len(msg.vehicles)} > {limits.max_vehicles}"
    ego = msg.ego
    r2 = (msg.sensor_range + limits.sensor_margin) ** 2
    ids = set()
    for v in (ego, *msg.vehicles):
        if not _finite(v.x, v.y, v.s, v.speed, v.accel, v.length):
            return f"non_finite: vehicle {v.id!r}"
        if not (max(abs(v.x), abs(v.y), abs(v.s)) <= limits.max_coordinate and 0 <= v.speed <= limits.max_speed
                and abs(v.accel) <= limits.max_accel and 0 < v.length <= limits.max_length):
            return f"out_of_range: vehicle {v.id!r}"
        if v.id in ids:
            return f"malformed: duplicate vehicle id {v.id!r}"
        ids.add(v.id)
        if sensed and v is not ego and (v.x - ego.x) ** 2 + (v.y - ego.y) ** 2 > r2:
            return f"outside_sensor_range: vehicle {v.id!r}"
    return None


def world_state_key(data: bytes) -> tuple[int, int] | None:
    """(episode_id, tick) of a serialized WorldState, read from its CDR bytes without deserializing the message
    (encapsulation, header.stamp, header.frame_id, then the two uint32): a repeat in a flood is dropped for the
    cost of this. None when the bytes cannot be a WorldState."""
    import struct
    if len(data) < 24 or data[1] not in (0, 1):
        return None
    little = data[1] == 1
    (n,) = struct.unpack_from("<I" if little else ">I", data, 12)
    off = 4 + ((16 + n - 4 + 3) & ~3)   # CDR aligns to 4 from the end of the 4-byte encapsulation header
    if n > 4096 or off + 8 > len(data):
        return None
    return struct.unpack_from("<II" if little else ">II", data, off)


def profile_problem(msg, min_samples: int = 2, limits: GuardLimits = LIMITS) -> str | None:
    """Why a SpeedProfile must not be used (reason: detail), or None. ``min_samples``: what the reader indexes."""
    n = len(msg.t)
    if not (len(msg.s) == len(msg.v) == len(msg.a) == len(msg.j) == n):
        return f"malformed: t, s, v, a, j have {n}, {len(msg.s)}, {len(msg.v)}, {len(msg.a)}, {len(msg.j)} samples"
    if n < min_samples:
        return f"too_short: {n} samples, {min_samples} needed"
    if n > limits.max_profile_samples:
        return f"too_long: {n} samples"
    if not _finite(msg.jerk_command, *msg.t, *msg.s, *msg.v, *msg.a, *msg.j):
        return "non_finite: a sample or jerk_command"
    if any(abs(j) > limits.max_jerk for j in msg.j):   # the samples are a motion; the command is clipped on use
        return f"out_of_range: a jerk sample beyond {limits.max_jerk} m/s^3"
    if msg.t[0] != 0.0 or any(b <= a for a, b in zip(msg.t, msg.t[1:])):
        return "malformed: t must start at 0 and increase"
    return None


def command_problem(msg) -> str | None:
    """Why a JerkCommand must not be applied, or None. A finite jerk of any size is applied clipped to the vehicle
    model's limits, as the supervisor checked it (a controller's raw command may be far beyond them)."""
    if not _finite(msg.jerk):
        return f"non_finite: jerk {msg.jerk!r}"
    return None


@dataclass
class TickSequence:
    """Which (episode, tick) a node may act on: the streams of ticks it follows. A message is acted on when it
    continues a stream (tick k + 1 of a stream at k, in its episode), starts an episode no stream follows (tick 0),
    or is the first one seen (a node may start mid-episode). A tick that repeats, or that a stream of its episode
    has already had (between its first tick and its last), is dropped. A jump (ticks skipped, an episode entered
    after its start) is not acted on when it comes: it is remembered, and it starts a stream of its own once the next
    message continues it (the ticks between were lost). A jump may land behind another stream of the episode, in
    ticks no stream has had: a lost world state of the bridge's, while a fake stream runs at ticks k + 1000, must
    not make every later tick of the bridge's "backwards" and so mute the episode (the adversary test's run of
    2026-12-22, on a loaded machine).

    A writer other than the bridge can so start a stream of its own, but never stop the real one: several streams
    of one episode are followed side by side, and every one that goes on is answered (an answer to a tick the bridge
    is not at is rejected there), so no injected tick, however far ahead, and no consistent fake stream, mutes the
    real ticks. Episode ids are not ordered across writers: an episode's tick 0 starts a stream whatever episodes
    were seen before, so that one message with an episode id far ahead cannot make the bridge's next episode
    "backwards". Until a stream of an episode has been continued (its start-up; before any stream, the node's), a
    tick earlier than every one of its streams is acted on too: DDS orders no two writers' messages, so another
    writer's copy (a tick far ahead) can reach a node before the bridge's first tick of the episode does, and would
    otherwise make that tick "backwards". At most ``max_streams`` are followed. The first let go are the dead ones
    (not continued within the last 2 * ``max_streams`` ticks acted on: an ended episode, a writer that stopped), the
    least recently continued first; then the one continued least often, so that a burst of short streams never
    displaces an established one. (Least continued alone let a young stream go first: at the start of an episode,
    the bridge's stream of a few ticks was let go for the previous episode's dead but longer fake streams.) The
    last ``max_candidates`` unconfirmed ticks are remembered. (DDS's publication sequence
    numbers could tell the writers apart, but rclpy's EventsExecutor cannot deliver MessageInfo to a callback.)

    Each stream carries a state (``accept`` returns it): a dict in which a node keeps what it accumulates over the
    stream's ticks (the traffic switch's estimate, the liveness rule's lag). It lives and goes with the stream by
    the rules above, so a writer beside the bridge can neither feed, reset nor evict the state the bridge's ticks
    are decided with; a jump starts a stream, and so a state, of its own."""
    max_streams: int = 16
    max_candidates: int = 16
    streams: dict = field(default_factory=dict)     # stream id -> [episode, last tick, messages, last use, state,
    #                                                   first tick]
    candidates: list = field(default_factory=list)  # unconfirmed (episode, tick), oldest first
    clock: int = 0

    def _continued(self, episode: int, tick: int):
        return next((sid for sid, s in self.streams.items() if s[0] == episode and s[1] == tick - 1), None)

    def problem(self, episode: int, tick: int) -> str | None:
        """None when (episode, tick) may be acted on; else the reason it is dropped."""
        if not self.streams or self._continued(episode, tick) is not None:
            return None
        mine = [s for s in self.streams.values() if s[0] == episode]
        lasts = [s[1] for s in mine]
        if tick in lasts:
            return f"repeated: episode {episode} tick {tick}"
        if not mine and tick == 0:
            return None                               # an episode starts
        starting = mine or list(self.streams.values())
        if all(s[2] == 1 for s in starting) and (episode, tick) < min((s[0], s[1]) for s in starting):
            return None                               # start-up: the earliest tick seen starts a stream
        had = next((s for s in mine if s[5] <= tick <= s[1]), None)
        if had is not None:
            # never a stream: its ticks would be those a stream already had, each planned afresh from another world
            # (the key (episode, tick) is what every answer is matched by)
            return (f"backwards: episode {episode} tick {tick} (a stream had ticks {had[5]}..{had[1]}; a source that "
                    f"restarts publishes a new episode_id)")
        if (episode, tick - 1) in self.candidates:
            return None   # it continues a jump seen before: a stream confirms it
        return f"unconfirmed_jump: episode {episode} tick {tick}" + (
            f" after tick {max(lasts)}" if lasts else f" (episodes followed: {sorted({s[0] for s in self.streams.values()})})")

    def accept(self, episode: int, tick: int) -> dict:
        """Act on (episode, tick): it continues its stream or starts one. Returns the stream's state."""
        self.clock += 1
        sid = self._continued(episode, tick)
        if sid is None:
            # a stream confirmed from a jump has had the ticks that came before it broken or unconfirmed too: a
            # valid copy of one of them later is "backwards", not a stream of its own
            first = tick
            while (episode, first - 1) in self.candidates:
                first -= 1
            sid = self.clock
            self.streams[sid] = [episode, tick, 0, 0, {}, first]
        s = self.streams[sid]
        s[1], s[2], s[3] = tick, s[2] + 1, self.clock
        if (episode, tick - 1) in self.candidates:
            self.candidates.remove((episode, tick - 1))
        while len(self.streams) > self.max_streams:
            del self.streams[min((k for k in self.streams if k != sid), key=self._keep_rank)]
        return s[4]

    def _keep_rank(self, sid) -> tuple:
        """The lowest is let go first: a dead stream, the least recently continued first; then a live one, the least
        continued first."""
        messages, used = self.streams[sid][2], self.streams[sid][3]
        live = self.clock - used <= 2 * self.max_streams
        return (live, messages if live else 0, used)

    def refuse(self, episode: int, tick: int) -> None:
        """A message of this (episode, tick) is not acted on (out of sequence, or broken): a jump, or a broken tick
        of a stream, is remembered, so that the next tick continues it into a stream (a broken tick of the real
        stream so makes the one after it no jump)."""
        why = self.problem(episode, tick)
        if (why is None or why.startswith("unconfirmed_jump")) and (episode, tick) not in self.candidates:
            self.candidates.append((episode, tick))
            del self.candidates[:-self.max_candidates]

    def check(self, episode: int, tick: int) -> str | None:
        """problem() and, when there is none, accept(); else refuse()."""
        why = self.problem(episode, tick)
        if why is None:
            self.accept(episode, tick)
        else:
            self.refuse(episode, tick)
        return why


@dataclass
class Drops:
    """Dropped inputs per reason (the part before ':' of a problem)."""
    counts: dict[str, int] = field(default_factory=dict)

    def add(self, problem: str) -> str:
        reason = problem.split(":", 1)[0]
        self.counts[reason] = self.counts.get(reason, 0) + 1
        return reason

    @property
    def total(self) -> int:
        return sum(self.counts.values())
