"""A message stamp from the simulation's seconds (merge_world.ros_io.to_time): the nearest nanosecond, never a second
behind. The bridge stamps /clock and the world state with a sum of 0.2 s ticks, which lands just below whole
seconds."""
import math
from fractions import Fraction

from hypothesis import given, strategies as st

from merge_world.ros_io import from_time, to_time


def ns(stamp) -> int:
    return stamp.sec * 10 ** 9 + stamp.nanosec


def test_a_sum_of_ticks_just_below_a_whole_second_is_stamped_at_it():
    t = 0.0
    stamps = []
    for _ in range(2000):     # 400 s of ticks: the float sum falls just below many whole seconds
        t += 0.2
        stamps.append(to_time(t))
    assert any(math.floor(k * 0.2 + 1e-9) != math.floor(sum([0.2] * k)) for k in range(1, 2000))   # the trap is there
    assert all(0 <= s.nanosec < 10 ** 9 for s in stamps)
    steps = {ns(b) - ns(a) for a, b in zip(stamps, stamps[1:])}
    assert steps == {200_000_000}      # the clock advances one tick a tick, never back by a second
    assert to_time(94.99999999999).sec == 95 and to_time(94.99999999999).nanosec == 0


@given(st.floats(min_value=0.0, max_value=1e6, allow_nan=False))
def test_a_stamp_is_the_nearest_nanosecond(t):
    s = to_time(t)
    assert 0 <= s.nanosec < 10 ** 9
    exact = Fraction(t) * 10 ** 9          # t's own value, in exact arithmetic
    assert abs(ns(s) - exact) <= Fraction(1, 2) + Fraction(t) * Fraction(1, 2 ** 52) * 10 ** 9   # t * 1e9's rounding
    assert abs(from_time(s) - t) <= 1e-9 + 1e-15 * t


@given(st.floats(min_value=0.0, max_value=1e6, allow_nan=False), st.floats(min_value=0.0, max_value=1e6,
                                                                             allow_nan=False))
def test_stamps_keep_the_order_of_times(a, b):
    if a <= b:
        assert ns(to_time(a)) <= ns(to_time(b))
