"""The beam (``match/beam.py``): on a route that repeats itself the restricted matcher
carries on at most ``FlowParams.beam`` stretches of tracks, and where one copy is the
walker's it answers as the unbounded restricted matcher does."""

from __future__ import annotations

import numpy as np

from intoer_app.match import FlowParams, make_matcher
from intoer_app.match.beam import beam_keep
from intoer_app.match.online import MAX_STEP


def _stretches(cols: np.ndarray, reach: int) -> int:
    return 0 if cols.size == 0 else int(np.count_nonzero(np.diff(cols) >= reach)) + 1


def test_the_cheapest_and_the_most_worth_keeping_stretches_are_kept():
    # four stretches (reach 5): columns 0-1, 10-11, 20, 40-41; cheapest matched node
    # 7, 3, 3, 1; the off-route row 10 everywhere but at column 0 (20)
    cols = np.array([0, 1, 10, 11, 20, 40, 41])
    m = np.array([[9, 7, 3, 8, 5, 1, 6], [8, 9, 9, 9, 3, 9, 9]])
    h = np.full(m.shape, 10)
    assert beam_keep(cols, m, h, 5, 0, 0) is None  # no limit
    assert beam_keep(cols, m, h, 5, 4, 0) is None  # all four fit
    assert list(beam_keep(cols, m, h, 5, 1, 0)) == [5, 6]  # the cheapest, by either ranking
    assert list(beam_keep(cols, m, h, 5, 2, 0)) == [2, 3, 5, 6]  # then 3 (the earlier of the tie)
    assert list(beam_keep(cols, m, h, 5, 1, 1)) == [0, 1, 5, 6]  # the route start's stretch kept too
    h[:, 0] = 20  # stretch 0-1 now beats its off-route node by 12: the most
    assert list(beam_keep(cols, m, h, 5, 1, 0)) == [0, 1, 5, 6]
    assert beam_keep(cols, m, h, 50, 1, 0) is None  # one stretch: everything is one reach apart


def _repeating_route(rng, place: int = 60, copies: int = 8, dim: int = 128):
    """A smooth synthetic route of ``copies`` copies of one ``place``-frame stretch: the
    first as the walker will see it, the others perturbed (look-alike places)."""
    base = (np.cumsum(rng.normal(0, 1, (place, dim)), axis=0) * 0.3).astype(np.float32)
    parts = [base] + [base + rng.normal(0, 0.6, base.shape).astype(np.float32) for _ in range(copies - 1)]
    route = np.concatenate(parts)
    return route, base, route.mean(0), route.std(0) + 1e-3


def _walk(beam: int, route, mean, std, query):
    p = FlowParams(c=0.9, still_cosine=1.0, beam=beam)
    m = make_matcher("online", route, mean, std, p, route_times=np.arange(len(route), dtype=float))
    assert m._sparse
    reach = max((p.k_plus_1 - 1) * p.subdivide + 1, MAX_STEP * p.subdivide)  # what one step joins
    held, answers = [], []
    for t, q in enumerate(query):
        answers.append(m.push(q, float(t)).route_index)
        held.append(_stretches(m._state.cols, reach))
    return answers, held


def test_a_repeating_route_carries_on_at_most_the_beam_and_answers_as_without_it():
    rng = np.random.default_rng(3)
    route, base, mean, std = _repeating_route(rng)
    truth = np.arange(5, 55)
    query = (base[truth] + rng.normal(0, 0.2, (truth.size, base.shape[1]))).astype(np.float32)
    free, held_free = _walk(0, route, mean, std, query)
    bounded, held_bounded = _walk(2, route, mean, std, query)
    assert max(held_free) > 4  # the look-alike copies hold tracks of their own
    assert max(held_bounded) <= 4  # two rankings' first two each
    assert bounded == free
    assert sum(a is not None and abs(a - t) <= 2 for a, t in zip(bounded, truth)) >= 0.8 * truth.size
