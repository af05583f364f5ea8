"""The water level's search (:class:`~v2gctl.optimal.plan.LevelSearch`) on model days.

A model day reaches a level ``L`` iff ``L <= top``; a miss reports the gap of the hour that
fell furthest short: the lowest of a few hours' gaps, each closing linearly (its own slope)
at or above ``top``, with a starved hour whose gap the level does not move at all above its
own kink, as on the planner's EV days.
"""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from v2gctl.optimal.plan import LevelSearch, Shortfall


def model_day(top: float, hours: list[tuple[float, float]], flat: float | None):
    """``attempt(level)`` of a day whose highest level is ``top``; ``hours`` are (root offset
    >= 0 above ``top``, slope < 0) of each hour's gap, one at offset 0 (the binding hour)."""
    tried: list[float] = []

    def gap(level: float) -> float:
        gaps = [slope * (level - (top + offset)) for offset, slope in hours]
        if flat is not None and level > top + flat:
            gaps.append(-0.03)  # a starved hour: short by the same whatever the level
        return min(gaps)

    def attempt(level: float) -> tuple[float | None, Shortfall | None]:
        tried.append(level)
        if level <= top:
            return level, None
        return None, Shortfall(0, "fixed", min(gap(level), -1e-9))

    return attempt, tried


days = st.tuples(
    st.floats(0.0, 1.0),  # where the top lies in the bracket
    st.lists(st.tuples(st.floats(0.0, 0.02), st.floats(-12.0, -0.5)), min_size=0, max_size=3),
    st.floats(-12.0, -0.5),  # the binding hour's slope
    st.one_of(st.none(), st.floats(0.001, 0.05)),
)


@given(days)
def test_level_search_finds_the_top_to_halving_precision_or_better(day):
    """The level found is reached, at most ``steps`` halvings' width below the top (what
    bisection guarantees), and never costs more than twice the halving steps."""
    share, others, slope, flat = day
    lo, hi, steps = 0.80, 0.96, 10
    top = lo + share * (hi - lo) * 0.999
    attempt, tried = model_day(top, [(0.0, slope), *others], flat)
    found = LevelSearch(lo, hi, steps).run(attempt)
    halved = (hi - lo) * 0.5**steps
    best = lo if found is None else found
    assert best <= top
    assert top - best <= halved * (1 + 1e-9)
    assert len(tried) <= 2 * steps
    assert all(lo < level < hi for level in tried)


def test_level_search_needs_fewer_tries_than_halving_on_a_straight_gap():
    """A fleet-limited day (the top a twentieth of the bracket up, the gap a straight line,
    as a fixed hour's on IEEE 34 EV days): at most half the halving steps, and 8x closer."""
    lo, hi, steps = 0.8079, 0.9567, 10
    top = 0.81641
    attempt, tried = model_day(top, [(0.0, -7.5)], None)
    search = LevelSearch(lo, hi, steps)
    found = search.run(attempt)
    assert found is not None and top - found <= search.tol
    assert len(tried) <= steps // 2
