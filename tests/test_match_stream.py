"""The streaming matcher (match/stream.py) against the paper's min-cost flow in OR-Tools,
and its motion model in time rather than frames. Every test runs with the compiled step
(``match/kernel.py``) and with the numpy one, which a board without a C compiler runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from intoer_app.match import FlowParams, kernel
from intoer_app.match.flow import integer_costs, motion_step_cost, solve_ortools
from intoer_app.match.online import OnlineFlowMatcher
from intoer_app.errors import ConfigError
from intoer_app.match.stream import COST, JUMP_M, StreamState, advance, backtrace, expected_steps, first_row, step_costs

SCALE = 1000


@pytest.fixture(params=["compiled", "numpy"], autouse=True)
def step_kind(request, monkeypatch):
    """Both implementations of the step: the compiled one (skipped where the install
    could not build it) and numpy's (the compiled one turned off)."""
    if request.param == "compiled" and not kernel.available():
        pytest.skip("the compiled step was not built")
    if request.param == "numpy":
        monkeypatch.setattr(kernel, "available", lambda: False)
    return request.param


def _stream(cost: np.ndarray, c: float, steps: np.ndarray, switch: float, block: int | None = None):
    """Run the streaming recursion over a whole matrix, one pace, no cap, and return
    (cost, columns, matched) of its cheapest path, backtraced over every row (``block``:
    columns stepped at a time, None = the default)."""
    mi, hi = integer_costs(cost, c, SCALE)
    sw = int(round(switch * SCALE))
    sc = np.rint(np.asarray(steps)[None, :] * SCALE).astype(np.int64)
    zero = np.zeros(cost.shape[1], np.int64)
    pace0 = np.zeros(1, np.int64)
    st = first_row(mi[0], hi[0], 1, pace0, zero)
    ptrs = []
    for i in range(1, cost.shape[0]):
        more = {} if block is None else {"block": block}
        st, ptr = advance(st, mi[i], hi[i], sc, sw, zero, pace0, None, None, **more)
        ptrs.append(ptr)
    end = st.best()
    total = st.base + int(st.m[0, end[1]] if end[2] else st.h[0, end[1]])
    path = backtrace(ptrs, end)
    return total, np.array([j for _, j, _ in path]), np.array([m for _, _, m in path])


@pytest.mark.parametrize("block", [None, 3])
@pytest.mark.parametrize("seed", range(12))
def test_stream_equals_ortools_min_cost_flow(seed, block):
    """Same optimum cost and the same path as OR-Tools on the paper's graph with the
    motion prior and the switch cost (random real-valued costs: no ties); also when the
    row is stepped a few columns at a time, as a wide row is."""
    rng = np.random.default_rng(seed)
    t, n = rng.integers(3, 14), rng.integers(4, 25)
    cost = rng.uniform(0.2, 1.6, (t, n))
    # a planted track so the path is not all hidden
    j0 = rng.integers(0, n // 2)
    for i in range(t):
        if j0 + i < n:
            cost[i, j0 + i] = rng.uniform(0.0, 0.5)
    c, switch, k = float(rng.uniform(0.7, 1.1)), float(rng.choice([0.0, 0.3])), 4
    steps = motion_step_cost(k, 0.2, float(rng.choice([0.5, 1.0, 2.0])))
    ref = solve_ortools(cost, c, k, 1, SCALE, steps, switch)
    total, cols, matched = _stream(cost, c, steps, switch, block)
    assert total == ref.cost
    assert np.array_equal(matched, ref.matched)
    assert np.array_equal(cols[matched], ref.columns[matched])


@pytest.mark.parametrize("block", [5, 64, 999])
def test_a_row_stepped_in_blocks_is_the_row_stepped_whole(block, step_kind, monkeypatch):
    """Nine paces, pace switches, blockers, the cap: stepping a wide row a block of
    columns at a time (over its own arrays, numpy's step) gives every cost and pointer of
    stepping it at once (with this run's step: the compiled one has no blocks)."""
    rng = np.random.default_rng(block)
    p, n = 9, 1000
    m0, h0 = rng.integers(0, 9000, (p, n)), rng.integers(0, 9000, (p, n))
    m0[:, rng.integers(0, n, 80)] = 2**29
    d, c, e = rng.integers(0, 2000, n), np.full(n, 700), rng.integers(0, 300, n)
    sc = step_costs(np.linspace(0.5, 2.0, p) * 6, 50, 0.3, 1, 32)
    switch = rng.integers(0, 500, (p, p))
    np.fill_diagonal(switch, 0)
    cost = rng.integers(0, 30, p)
    state = lambda: StreamState(m0.astype(COST), h0.astype(COST))  # noqa: E731
    whole = advance(state(), d, c, sc, 300, e, cost, switch, 8000, block=n)
    monkeypatch.setattr(kernel, "available", lambda: False)  # blocks are the numpy step's
    parts = advance(state(), d, c, sc, 300, e, cost, switch, 8000, block=block)
    assert whole[0].base == parts[0].base
    assert np.array_equal(whole[0].m, parts[0].m) and np.array_equal(whole[0].h, parts[0].h)
    for name in ("s_m", "s_h", "flags", "paces"):
        assert np.array_equal(getattr(whole[1], name), getattr(parts[1], name)), name
    assert whole[1].best == parts[1].best


def test_costs_are_32_bit_and_the_scale_keeps_them_in_range():
    """The step holds costs in 32 bits; a ``scale`` that could overflow them is refused
    in one line naming the setting."""
    st = first_row(np.arange(6), np.full(6, 3), 2, np.zeros(2, np.int64), np.zeros(6, np.int64))
    st, _ = advance(st, np.arange(6), np.full(6, 3), np.zeros((2, 2), np.int64), 1, np.zeros(6, np.int64),
                    np.zeros(2, np.int64), None, None)
    assert st.m.dtype == COST and st.h.dtype == COST
    with pytest.raises(ConfigError, match="scale"):
        FlowParams(scale=10**6)
    with pytest.raises(ConfigError, match="at most 16 paces"):  # a pace takes 4 bits of a pointer
        FlowParams(paces=tuple(np.linspace(0.5, 2.0, 17)))


def test_relocalization_cap_bounds_every_node():
    """With the cap, any node is at most ``relocalize`` above the cheapest one, so a
    walker found elsewhere costs a bounded price."""
    rng = np.random.default_rng(3)
    d = np.rint(rng.uniform(0, 2, (30, 50)) * SCALE).astype(np.int64)
    h = np.full(50, 950, np.int64)
    z, pace0 = np.zeros(50, np.int64), np.zeros(1, np.int64)
    sc = np.rint(motion_step_cost(4, 0.2, 1.0)[None] * SCALE).astype(np.int64)
    st = first_row(d[0], h, 1, pace0, z)
    jumped = 0
    for i in range(1, 30):
        st, ptr = advance(st, d[i], h, sc, 300, z, pace0, None, 1000)
        assert min(st.m.min(), st.h.min()) == 0
        assert max(st.m.max(), st.h.max()) <= 1000
        jumped += int(ptr.flag(JUMP_M).sum())
    assert jumped > 0


def test_step_costs_follow_the_clock():
    """Pace 1 on a route recorded at 10 frames/s walked at 4 frames/s expects 2.5
    columns a frame; the two neighbouring whole steps are the free ones."""
    e = expected_steps(np.array([1.0]), 0.25, 0.1)
    assert e[0] == pytest.approx(2.5)
    sc = step_costs(e, 0.2, 0.0, SCALE, 32)
    assert sc[0, 2] == sc[0, 3] == 0 and sc[0, 1] > 0 and sc[0, 4] > 0
    still = step_costs(e, 0.2, 1.0, SCALE, 32)
    assert still[0, 0] == 0  # a repeated view may stand still for free


def _street(n: int, dim: int = 64, seed: int = 0) -> np.ndarray:
    """A route whose neighbouring places look alike (a smooth random walk of views)."""
    rng = np.random.default_rng(seed)
    steps = rng.normal(0, 1, (n * 10, dim)).astype(np.float32)
    walk = np.cumsum(steps, axis=0) * 0.1 + rng.normal(0, 3, dim).astype(np.float32)
    return walk  # one "view" per tenth of a route frame


def test_same_walk_at_two_frame_rates_gives_the_same_positions():
    """Route recorded at 10 frames/s; the same walk seen at 10 and at 2 frames/s (a
    slow board, or frames dropped) is followed to the same place at every common
    moment. Counting frames instead of seconds, the 2 frames/s walk would move 5 route
    frames a frame, beyond any pace hypothesis."""
    fine = _street(60)
    route = fine[::10][:60]  # one route frame per 0.1 s of the recording
    times = np.arange(len(route)) * 0.1
    mean, std = route.mean(0), route.std(0) + 1e-3
    rng = np.random.default_rng(5)
    views = fine + rng.normal(0, 0.02, fine.shape).astype(np.float32)

    def walk(fps: float) -> dict[float, int | None]:
        m = OnlineFlowMatcher(route, mean, std, FlowParams(c=0.9), route_times=times)
        out = {}
        for k in range(int(5.8 * fps)):
            t = k / fps
            out[round(t, 3)] = m.push(views[int(round(t * 100))], t).route_index
        return out

    at10, at2 = walk(10.0), walk(2.0)
    common = [t for t in at2 if t in at10 and t >= 1.0]
    assert len(common) >= 9
    for t in common:
        truth = t * 10
        assert at2[t] is not None and abs(at2[t] - truth) <= 2, (t, at2[t])
        assert at10[t] is not None and abs(at10[t] - truth) <= 2, (t, at10[t])


def test_honest_protocols_hold_no_time_hole():
    """Every honest walk's route has contiguous times, however it was cut."""
    from intoer_app.evaluation.protocols import all_walks

    data = Path(__file__).resolve().parents[2] / "shared" / "datasets"
    if not (data / "gardens_point_walking").is_dir():
        pytest.skip(f"datasets not found at {data}")
    walks = all_walks(data)
    assert {w.protocol for w in walks} >= {"pace_0.5", "stops", "detour", "shortcut", "join_mid"}
    for w in walks:
        assert np.allclose(np.diff(w.route_times), 1.0 / w.fps)
        assert len(w.gt) == len(w.walk_frames)
    # the walks that leave, skip, join or enter the route do it at two places on each dataset
    for protocol in ("detour", "shortcut", "join_mid", "start_before"):
        for dataset in {w.dataset for w in walks}:
            at = {(w.route_frames, w.walk_frames) for w in walks if w.protocol == protocol and w.dataset == dataset}
            assert len(at) == 2, (protocol, dataset)
    detour = next(w for w in walks if w.protocol == "detour")
    assert (detour.gt.lo < 0).sum() > 10  # the walk really leaves the route
    # board rate: the 2x walk's frames, on a clock that says the walker keeps the pace
    rate, fast = (next(w for w in walks if w.name == f"gp_day_{p}") for p in ("rate_0.5", "pace_2"))
    assert rate.walk_frames == fast.walk_frames and rate.route_frames == fast.route_frames
    assert np.allclose(np.diff(rate.walk_times), 2.0 / rate.fps)
    assert np.allclose(np.diff(fast.walk_times), 1.0 / fast.fps)
