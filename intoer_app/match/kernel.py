"""The matcher's per-frame inner loops compiled in C (``_kernel.c``), when the install built them.

In numpy each of these loops is a few dozen whole-row operations, and on the rows a
frame steps (9 paces x 1,000-3,000 columns) their per-call cost, not the arithmetic,
is the frame's time; the C loops do the same integer arithmetic with the same
tie-breaking in one pass each, so the answers are the numpy ones
(``tests/test_match_kernel.py``):

- ``step_columns``: one row of the recursion (``stream._step_columns``), in place;
- ``step_costs``: the frame's motion prior (``online.OnlineFlowMatcher._steps``);
- ``settle``: the new row made relative and capped (``stream.settle``);
- ``hidden_step``, ``hidden_fold``, ``hidden_offer``: the off-route row's pieces
  (``hidden_row.HiddenRow``), merges of sorted breakpoints;
- ``gather``: the previous row laid out on the new step's columns
  (``online.OnlineFlowMatcher._gather``);
- ``quantize16``: a query vector in 16 bits for the dot loops (``route_vectors.quantize16``);
- ``prune``: the columns worth keeping, the state and the newest pointers compacted
  in place (``online.OnlineFlowMatcher._prune``, ``stream.Pointers.kept``);
- ``margin_terms``: the least costs the answer's confidence compares
  (``online.margin_terms``);
- ``spans_layout``, ``held_layout``: the step's columns from the spans it needs
  (``online.spans_layout``), after numpy's sort, or merging the held columns' spans
  (sorted already) with the few others;
- ``Standardizer``: the query's running statistics, applied and then learnt from
  (``similarity.RunningStandardizer.push``), in double and float to the bit;
- ``RouteCosts``: a frame's matching costs from the route's codes: the cosines,
  the evidence weight, the sub-columns' blend and the off-route test
  (``online.OnlineFlowMatcher._matching_costs``);
- ``dot_u8``, ``dot_i8``, ``top_i8``: the route's 8-bit codes, its principal axes and its
  index against a query quantized to 16 bits (``route_vectors``), read once where numpy
  makes a float copy first; exact integer sums (numpy's float32 BLAS sums of the same
  products round in their last bits; its index search keeps the same frames, tested).

``pip install`` builds the library where a C compiler is (``setup.py``: optional, so an
install without one still succeeds and runs numpy); ``INTOER_KERNEL=numpy`` turns it off.
"""

from __future__ import annotations

import ctypes
import importlib.util
import os

import numpy as np

_I32 = np.int32
_P, _INT, _I64, _C32 = ctypes.c_void_p, ctypes.c_int, ctypes.c_int64, ctypes.c_int32
_SIGNATURES = {  # C function: (return type, argument types), as _kernel.c declares them
    "intoer_step_columns": (_INT, [_INT, _I64, _INT, _P, _P, _P, _P, _P, _C32, _P, _P, _P, _P, _P, _P, _P]),
    "intoer_dot_u8": (None, [_P, _I64, _P, _I64, _P, _P]),
    "intoer_dot_i8": (None, [_P, _I64, _I64, _P, _P]),
    "intoer_top_i8": (_I64, [_P, _I64, _I64, _P, _I64, _P, _P]),
    "intoer_hidden_step": (_I64, [_INT, _I64, _P, _P, _I64, _I64, _P, _INT, _C32, _P, _P, _P, _I64]),
    "intoer_hidden_lowered": (_I64, [_INT, _I64, _P, _P, _I64, _P, _P, _P, _P]),
    "intoer_hidden_fold": (_I64, [_INT, _I64, _P, _P, _I64, _I64, _P, _P, _I64, _P, _P, _P, _I64]),
    "intoer_hidden_offer": (None, [_INT, _I64, _P, _P, _I64, _P, _P, _P, ctypes.c_uint8]),
    "intoer_gather": (_INT, [_INT, _I64, _P, _I64, _P, _P, _I64, _P, _P, _P, _C32, _P, _P, _P]),
    "intoer_quantize16": (ctypes.c_double, [_I64, _P, _P, _P]),
    "intoer_spans_layout": (_I64, [_I64, _P, _P, _I64, _P, _I64]),
    "intoer_prune": (_I64, [_INT, _I64, _P, _P, _P, _P, _C32, _INT, _C32, _P, _P, _P, _P, _P, _P, _P]),
    "intoer_margin_terms": (_INT, [_INT, _I64, _P, _P, _P, _P, _I64, _I64, _P]),
    "intoer_matching_costs": (None, [_P, _P, _I64, _P, ctypes.c_double, ctypes.c_double, ctypes.c_double, _P,
                                     _I64, _P, _P, _P, _P]),
    "intoer_settle": (_I64, [_INT, _I64, _P, _P, _P, _INT, _C32]),
    "intoer_step_costs": (_I64, [_INT, _P, ctypes.c_double, ctypes.c_double, ctypes.c_double, ctypes.c_double,
                                 ctypes.c_double, ctypes.c_double, _I64, _I64, _P]),
    "intoer_held_layout": (_I64, [_I64, _P, _I64, _I64, _P, _P, _I64, _I64, _P, _I64]),
    "intoer_standardize": (None, [_I64, _P, ctypes.c_double, _I64, _P, _P, _P, _P, _P, _P, ctypes.c_float, _P, _P]),
}


def _load() -> ctypes.CDLL | None:
    if os.environ.get("INTOER_KERNEL", "").strip().lower() == "numpy":
        return None
    try:
        spec = importlib.util.find_spec("intoer_app.match._kernel")
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.origin:
        return None
    try:
        lib = ctypes.CDLL(spec.origin)
        for name, (restype, argtypes) in _SIGNATURES.items():
            fn = getattr(lib, name)
            fn.restype, fn.argtypes = restype, argtypes
    except (OSError, AttributeError):  # not loadable here, or a library from an older build
        return None
    return lib


_LIB = _load()


def available() -> bool:
    """Whether the compiled loops are in use (``intoer bench`` reports it)."""
    return _LIB is not None


_char_at, _address = ctypes.c_char.from_buffer, ctypes.addressof
_NONE = np.iinfo(np.int64).max  # margin_terms: no such node


def _ptr(a: np.ndarray) -> int:
    """The address of ``a``'s first value. Through the buffer protocol where ``a`` is
    writable and not empty (0.2 us; ``a.ctypes.data`` builds an object: 0.9 us, and a
    frame passes 25-85 arrays to C)."""
    try:
        return _address(_char_at(a))
    except (TypeError, ValueError):  # read-only or empty
        return a.ctypes.data


def step_columns(m0: np.ndarray, h0: np.ndarray, d: np.ndarray, c: np.ndarray, sc: np.ndarray,
                 switch: int, entry: np.ndarray, pace_cost: np.ndarray,
                 pace_switch: np.ndarray | None) -> tuple[np.ndarray, ...]:
    """``stream._step_columns`` in C, over ``m0`` and ``h0`` in place (they are consumed
    when they are contiguous int32, as the matcher's are)."""
    m, h = np.ascontiguousarray(m0, _I32), np.ascontiguousarray(h0, _I32)
    n_p, n = m.shape
    k = sc.shape[1]
    # one call each, no generators: on a 200-frame route the wrapper is a tenth of the step
    d, c, entry = np.ascontiguousarray(d, _I32), np.ascontiguousarray(c, _I32), np.ascontiguousarray(entry, _I32)
    pace_cost, sc = np.ascontiguousarray(pace_cost, _I32), np.ascontiguousarray(sc, _I32)
    ps = None if pace_switch is None else np.ascontiguousarray(pace_switch, _I32)
    if d.size != n or c.size != n or entry.size != n or pace_cost.size != n_p or sc.shape[0] != n_p \
            or (ps is not None and ps.shape != (n_p, n_p)) or h.shape != m.shape:
        raise ValueError("compiled step: the rows' shapes do not agree")
    out = np.empty((4, n_p, n), np.uint8)  # one allocation: the four rows are read and kept together
    s_m, s_h, flags, paces = out[0], out[1], out[2], out[3]
    at, size = _ptr(out), n_p * n
    rc = _LIB.intoer_step_columns(n_p, n, k, _ptr(m), _ptr(h), _ptr(d), _ptr(c), _ptr(sc), int(switch),
                                  _ptr(entry), _ptr(pace_cost), None if ps is None else _ptr(ps),
                                  at, at + size, at + 2 * size, at + 3 * size)
    if rc == -2:
        raise MemoryError("compiled step: out of memory for one tile of columns")
    if rc != 0:
        raise ValueError(f"compiled step: {n_p} paces and {k} steps are out of its range (16, 256)")
    return m, h, s_m, s_h, flags, paces


def int_rows(m: np.ndarray, h: np.ndarray) -> bool:
    """Whether ``m`` and ``h`` are (P, N) rows of costs the compiled passes read as they
    are (contiguous int32 of one shape); callers fall back to numpy otherwise."""
    return (m.dtype == _I32 and h.dtype == _I32 and m.flags.c_contiguous and h.flags.c_contiguous
            and m.shape == h.shape and m.ndim == 2)


def step_costs(paces: np.ndarray, dt: float, spacing: float, penalty: float, still: float, stand: float,
               scale: int, max_step: int, k_min: int) -> np.ndarray:
    """``online.OnlineFlowMatcher._steps`` in C: ``stream.expected_steps`` and
    ``stream.step_costs`` of one frame, widened to ``k_min`` columns."""
    paces = np.ascontiguousarray(paces, np.float64)
    n_p = paces.size
    room = max(int(max_step), int(k_min), 2)
    out = np.empty(n_p * room, _I32)
    width = _LIB.intoer_step_costs(n_p, _ptr(paces), float(dt), float(spacing), float(penalty), float(still),
                                   float(stand), float(scale), int(max_step), int(k_min), _ptr(out))
    if width < 0:
        raise ValueError(f"compiled motion prior: {n_p} paces out of its range (1..16)")
    return out[:n_p * width].reshape(n_p, width)


def settle(m: np.ndarray, h: np.ndarray, flags: np.ndarray, cap: int | None) -> int:
    """``stream.settle`` in C, in place: the row less its least value (returned), then
    capped and flagged."""
    if not int_rows(m, h) or flags.dtype != np.uint8 or not flags.flags.c_contiguous or flags.shape != m.shape:
        raise ValueError("compiled settle: the rows' shapes do not agree")
    return int(_LIB.intoer_settle(m.shape[0], m.shape[1], _ptr(m), _ptr(h), _ptr(flags), int(cap is not None),
                                  int(cap or 0)))


def _operands(rows: np.ndarray, dtype: type, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, D) ``rows`` and the query vector ``w`` as the dot loops read them: of the
    loops' types already (a cast would wrap or truncate silently), contiguous, one query
    value per row value."""
    if np.asarray(rows).dtype != dtype:
        raise ValueError(f"compiled dot: the rows must be {np.dtype(dtype).name}")
    if np.asarray(w).dtype != np.int16:
        raise ValueError("compiled dot: the query vector must be int16 (route_vectors.quantize16)")
    rows, w = np.ascontiguousarray(rows), np.ascontiguousarray(w)
    if rows.ndim != 2 or w.shape != (rows.shape[1],):
        raise ValueError("compiled dot: the rows' and the vector's shapes do not agree")
    return rows, w


def dot_u8(rows: np.ndarray, at: np.ndarray | None, w: np.ndarray) -> np.ndarray:
    """``rows[at] @ w`` as exact int64 for (N, D) uint8 ``rows`` and an int16 ``w``
    (``at`` None: all rows)."""
    rows, w = _operands(rows, np.uint8, w)
    idx = None if at is None else np.ascontiguousarray(at, np.int64)
    count = rows.shape[0] if idx is None else idx.size
    if idx is not None and idx.size and (idx.min() < 0 or idx.max() >= rows.shape[0]):
        raise IndexError("compiled dot: a row index is outside the route")
    out = np.empty(count, np.int64)
    _LIB.intoer_dot_u8(_ptr(rows), rows.shape[1], None if idx is None else _ptr(idx), count, _ptr(w), _ptr(out))
    return out


class _CostsRoute(ctypes.Structure):
    """``CostsRoute`` of ``_kernel.c``, field for field."""

    _fields_ = [("rows", _P), ("D", _I64), ("n", _I64), ("norm", _P), ("col_of_frame", _P), ("n_cols", _I64),
                ("lo", _P), ("hi", _P), ("fr", _P), ("u", _I64), ("hid", _P), ("c", ctypes.c_double),
                ("scale", ctypes.c_double), ("sw2", _I64)]


class RouteCosts:
    """``online.OnlineFlowMatcher._matching_costs`` in one C pass: (sim, col_cost, d, hid)
    of the route's 8-bit codes ``rows`` against a query's 16-bit vector. The route's side
    (its codes and norms, the columns of its frames, the sub-columns' blend, the off-route
    costs ``hid``, the hidden cost ``c``, the scale and the switch cost) is checked and
    handed to C once, when the matcher is built: on a 200-frame route the checks and the
    arguments of every frame took 25 of its 90 us."""

    def __init__(self, rows: np.ndarray, norm: np.ndarray, col_of_frame: np.ndarray, n_cols: int,
                 lo: np.ndarray, hi: np.ndarray, fr: np.ndarray, u: int, hid: np.ndarray, c: float,
                 scale: float, switch: int) -> None:
        if np.asarray(rows).dtype != np.uint8 or np.ndim(rows) != 2:
            raise ValueError("compiled costs: the route's codes must be (N, D) uint8")
        rows = np.ascontiguousarray(rows)
        n, self.dim = rows.shape
        lo, hi, cof = (np.ascontiguousarray(x, np.int64) for x in (lo, hi, col_of_frame))
        fr, norm, hid = np.ascontiguousarray(fr, np.float64), np.ascontiguousarray(norm, np.float32), \
            np.ascontiguousarray(hid, _I32)
        self.n_sub, self.n_cols = lo.size, int(n_cols)
        # the values of lo, hi and col_of_frame are the matcher's own, built with the route
        # (SubColumns, RouteAxis): their shapes are checked, here once
        if (hi.shape != (self.n_sub,) or fr.shape != (self.n_sub,) or hid.shape != (self.n_sub,)
                or norm.shape != (n,) or cof.shape != (n,) or n > self.n_cols or (u == 1 and self.n_sub > self.n_cols)):
            raise ValueError("compiled costs: the route's arrays do not agree")
        self.n = n
        self.hid = hid
        self._keep = (rows, norm, cof, lo, hi, fr, hid)  # the C side points into these
        self._route = _CostsRoute(_ptr(rows), self.dim, n, _ptr(norm), _ptr(cof), self.n_cols, _ptr(lo), _ptr(hi),
                                  _ptr(fr), int(u), _ptr(hid), float(c), float(scale), 2 * int(switch))
        self._ref = ctypes.byref(self._route)

    def __call__(self, frames: np.ndarray | None, w: np.ndarray, s: float, base: float, weight: float,
                 real: np.ndarray | None) -> tuple[np.ndarray, ...]:
        """The costs of the route frames ``frames`` (None: every frame) for the query's
        ``w`` (scale ``s``, affine part ``base``), its evidence ``weight``, on the layout
        ``real`` (None: every sub-column; then ``hid`` itself comes back)."""
        if w.dtype != np.int16 or w.shape != (self.dim,) or not w.flags.c_contiguous:
            raise ValueError("compiled costs: the query vector must be contiguous int16 of the codes' length")
        idx = None if frames is None else np.ascontiguousarray(frames, np.int64)
        count = self.n if idx is None else idx.size
        if idx is not None and idx.size and (idx.min() < 0 or idx.max() >= self.n):
            raise IndexError("compiled costs: a frame is outside the route")
        lay = None if real is None else np.ascontiguousarray(real, np.int64)
        if lay is not None and lay.size and lay.max() >= self.n_sub:
            raise ValueError("compiled costs: the layout is outside the route's sub-columns")
        size = self.n_sub if lay is None else lay.size
        # one allocation for the four outputs (float64 first, so each part is aligned)
        n_hid = 0 if lay is None else size
        buf = np.empty(8 * self.n_cols + 4 * (count + size + n_hid), np.uint8)
        at = _ptr(buf)
        col_cost = buf[:8 * self.n_cols].view(np.float64)
        o = 8 * self.n_cols
        sim = buf[o:o + 4 * count].view(np.float32)
        d = buf[o + 4 * count:o + 4 * (count + size)].view(_I32)
        hid_out = None if lay is None else buf[o + 4 * (count + size):].view(_I32)
        _LIB.intoer_matching_costs(self._ref, None if idx is None else _ptr(idx), count, _ptr(w), float(s),
                                   float(base), float(weight), None if lay is None else _ptr(lay), size, at,
                                   at + o, at + o + 4 * count, None if lay is None else at + o + 4 * (count + size))
        return sim, col_cost, d, self.hid if hid_out is None else hid_out


def dot_i8(rows: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``rows @ w`` as exact int64 for (R, D) int8 ``rows`` and an int16 ``w``."""
    rows, w = _operands(rows, np.int8, w)
    out = np.empty(rows.shape[0], np.int64)
    _LIB.intoer_dot_i8(_ptr(rows), rows.shape[1], rows.shape[0], _ptr(w), _ptr(out))
    return out


def top_i8(rows: np.ndarray, w: np.ndarray, k: int) -> np.ndarray:
    """The ``k`` rows of (N, D) int8 ``rows`` with the largest ``rows @ w`` (int16 ``w``),
    ascending; of equal sums the earlier rows (numpy's stable sort)."""
    rows, w = _operands(rows, np.int8, w)
    k = max(0, min(int(k), rows.shape[0]))
    best, val = np.empty(max(k, 1), np.int64), np.empty(max(k, 1), np.int64)
    got = _LIB.intoer_top_i8(_ptr(rows), rows.shape[0], rows.shape[1], _ptr(w), k, _ptr(best), _ptr(val))
    return best[:got].copy()


def _pieces(x: np.ndarray, v: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """The first ``count`` pieces of a C function's output: the C side moved the rows of
    ``v`` together (``join_equal``), so both are views of the start of their buffers."""
    return x[:count], v.reshape(-1)[:v.shape[0] * count].reshape(v.shape[0], count)


def hidden_step(starts: np.ndarray, values: np.ndarray, n: int, k: int, add: np.ndarray,
                cap: int | None, switch: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """``hidden_row.HiddenRow.step`` in C: the new row's (starts, values)."""
    starts = np.ascontiguousarray(starts, np.int64)
    values = np.ascontiguousarray(values, _I32)
    n_p, s = values.shape
    add = np.asarray(add, _I32)
    add = np.ascontiguousarray(add) if add.shape == (n_p,) else np.full(n_p, add, _I32)  # no broadcast_to: 5 us
    sw = None if switch is None else np.ascontiguousarray(switch, _I32)
    if starts.shape != (s,) or (sw is not None and sw.shape != (n_p, n_p)):
        raise ValueError("compiled off-route step: the row's shapes do not agree")
    width = 2 * s
    x, v = np.empty(width, np.int64), np.empty((n_p, width), _I32)
    got = _LIB.intoer_hidden_step(n_p, s, _ptr(starts), _ptr(values), int(n), int(k), _ptr(add),
                                  int(cap is not None), int(cap or 0), None if sw is None else _ptr(sw),
                                  _ptr(x), _ptr(v), width)
    if got == -2:
        raise MemoryError("compiled off-route step: out of memory")
    if got < 0:
        raise ValueError(f"compiled off-route step: {n_p} paces or {s} pieces out of its range")
    return _pieces(x, v, got)


def hidden_fold(starts: np.ndarray, values: np.ndarray, n: int, cols: np.ndarray, vals: np.ndarray,
                where: np.ndarray | None) -> tuple[np.ndarray, np.ndarray] | None:
    """``hidden_row.HiddenRow.fold`` in C: the new row's (starts, values), None when no
    column lowers it. Columns below 0 (a layout's blockers) are skipped."""
    starts = np.ascontiguousarray(starts, np.int64)
    values = np.ascontiguousarray(values, _I32)
    cols = np.ascontiguousarray(cols, np.int64)
    vals = np.ascontiguousarray(vals, _I32)
    n_p, s = values.shape
    c = cols.size
    wh = None if where is None else np.ascontiguousarray(where, np.bool_).view(np.uint8)
    if starts.shape != (s,) or vals.shape != (n_p, c) or (wh is not None and wh.shape != (c,)):
        raise ValueError("compiled off-route fold: the row's shapes do not agree")
    lowered = np.empty(max(c, 1), np.int64)
    count = _LIB.intoer_hidden_lowered(n_p, s, _ptr(starts), _ptr(values), c, _ptr(cols), _ptr(vals),
                                       None if wh is None else _ptr(wh), _ptr(lowered))
    if count == 0:
        return None
    width = s + 2 * count  # sized by the columns that lower the row, not by the layout
    x, v = np.empty(width, np.int64), np.empty((n_p, width), _I32)
    got = _LIB.intoer_hidden_fold(n_p, s, _ptr(starts), _ptr(values), int(n), c, _ptr(cols), _ptr(vals),
                                  count, _ptr(lowered), _ptr(x), _ptr(v), width)
    if got == -2:
        raise MemoryError("compiled off-route fold: out of memory")
    if got < 0:
        raise ValueError(f"compiled off-route fold: {n_p} paces or {s} pieces out of its range")
    return _pieces(x, v, got)


def hidden_offer(starts: np.ndarray, values: np.ndarray, cols: np.ndarray, h: np.ndarray,
                 flags: np.ndarray, jump: int) -> None:
    """The row's costs offered to a layout's hidden nodes ``h`` (P, L), in place: where the
    row is cheaper a node takes its cost and ``flags`` gets ``jump``; a blocker (column
    below 0) is offered out of reach."""
    starts = np.ascontiguousarray(starts, np.int64)
    values = np.ascontiguousarray(values, _I32)
    cols = np.ascontiguousarray(cols, np.int64)
    n_p, s = values.shape
    if (h.dtype != _I32 or flags.dtype != np.uint8 or not h.flags.c_contiguous or not flags.flags.c_contiguous
            or h.shape != (n_p, cols.size) or flags.shape != h.shape or starts.shape != (s,)):
        raise ValueError("compiled off-route offer: the row's shapes do not agree")
    _LIB.intoer_hidden_offer(n_p, s, _ptr(starts), _ptr(values), cols.size, _ptr(cols), _ptr(h), _ptr(flags),
                             int(jump))


def gather(real: np.ndarray, starts: np.ndarray, values: np.ndarray, have: np.ndarray, pm: np.ndarray,
           ph: np.ndarray, cap: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``online.OnlineFlowMatcher._gather`` in C: (m, h, held) on the layout ``real``."""
    real, starts, have = (np.ascontiguousarray(real, np.int64), np.ascontiguousarray(starts, np.int64),
                          np.ascontiguousarray(have, np.int64))
    values, pm, ph = np.ascontiguousarray(values, _I32), np.ascontiguousarray(pm, _I32), np.ascontiguousarray(ph, _I32)
    n_p, s = values.shape
    if starts.shape != (s,) or pm.shape != (n_p, have.size) or ph.shape != pm.shape:
        raise ValueError("compiled gather: the rows' shapes do not agree")
    m, h = np.empty((n_p, real.size), _I32), np.empty((n_p, real.size), _I32)
    held = np.empty(real.size, np.bool_)
    if _LIB.intoer_gather(n_p, real.size, _ptr(real), s, _ptr(starts), _ptr(values), have.size, _ptr(have),
                          _ptr(pm), _ptr(ph), int(cap), _ptr(m), _ptr(h), _ptr(held)) < 0:
        raise MemoryError("compiled gather: out of memory")
    return m, h, held


def prune(m: np.ndarray, h: np.ndarray, cols: np.ndarray, ahead: np.ndarray, switch: int, cap: int | None,
          pointers: tuple[np.ndarray, ...] | None) -> tuple[np.ndarray, ...]:
    """``online.OnlineFlowMatcher._prune`` and ``stream.Pointers.kept`` in one C pass:
    (m, h, cols, keep, pointers, slot) of the kept columns. ``m``, ``h`` (P, L) and the
    row's four pointer arrays (or None) are compacted in place and come back as views of
    their own buffers: the caller lets the arrays it passed go."""
    n_p, n = m.shape
    cols, ahead = np.ascontiguousarray(cols, np.int64), np.ascontiguousarray(ahead, _I32)
    if not int_rows(m, h) or cols.shape != (n,) or ahead.shape != (n,):
        raise ValueError("compiled prune: the rows' shapes do not agree")
    if pointers is not None and any(a.dtype != np.uint8 or not a.flags.c_contiguous or a.shape != m.shape
                                    for a in pointers):
        raise ValueError("compiled prune: the pointer rows' shapes do not agree")
    cols_out, keep = np.empty(n, np.int64), np.empty(n, np.bool_)
    slot = None if pointers is None else np.empty(n, np.int32)
    ptrs = (None,) * 4 if pointers is None else tuple(_ptr(a) for a in pointers)
    k = _LIB.intoer_prune(n_p, n, _ptr(m), _ptr(h), _ptr(cols), _ptr(ahead), int(switch), int(cap is not None),
                          int(cap or 0), _ptr(cols_out), _ptr(keep), *ptrs, None if slot is None else _ptr(slot))
    if k == -1:
        raise ValueError("compiled prune: a row of more than 2^31 columns")
    if k < 0:
        raise MemoryError("compiled prune: out of memory")

    def front(a: np.ndarray) -> np.ndarray:
        """The kept columns: a view of their buffer, or a copy of their own when the
        buffer is over 256 KB (the free start's rows, 9 x 216k at 36k frames, and the
        pointer rows kept for nine frames after it: such buffers must go, as numpy's
        ``take`` lets them; a frame's rows on a walk are smaller and stay)."""
        kept_part = a.reshape(-1)[:n_p * k].reshape(n_p, k)
        whole = a.base if isinstance(a.base, np.ndarray) else a
        return kept_part.copy() if k < n and whole.nbytes > 1 << 18 else kept_part

    kept = None if pointers is None else tuple(front(a) for a in pointers)
    cols_kept = cols_out[:k].copy() if k < n and cols_out.nbytes > 1 << 18 else cols_out[:k]
    return front(m), front(h), cols_kept, keep, kept, slot


def margin_terms(m: np.ndarray, h: np.ndarray, column: int, reach: int, real: np.ndarray | None,
                 cols: np.ndarray | None) -> tuple[float, float, float, float, bool]:
    """``online.margin_terms`` in C, from the newest row's (P, L) int32 ``m`` and ``h``
    (each column's cheapest pace taken here): the same integers, as floats, inf for none."""
    n_p, n = m.shape
    if not int_rows(m, h) or not 0 <= column < n:
        raise ValueError("compiled margins: the rows' shapes do not agree")
    if cols is not None:
        cols = np.ascontiguousarray(cols, np.int64)
    if real is not None:
        real = np.ascontiguousarray(real, np.bool_)
    if (cols is not None and cols.shape != (n,)) or (real is not None and real.shape != (n,)):
        raise ValueError("compiled margins: the columns' shapes do not agree")
    out = np.empty(4, np.int64)
    recorded = _LIB.intoer_margin_terms(n_p, n, _ptr(m), _ptr(h), None if cols is None else _ptr(cols),
                                        None if real is None else _ptr(real), int(column), int(reach), _ptr(out))
    if recorded < 0:
        raise MemoryError("compiled margins: out of memory")
    cm, ch, far, own = (np.inf if v == _NONE else float(v) for v in out.tolist())
    return cm, ch, far, own, bool(recorded)


class Standardizer:
    """``RunningStandardizer``'s ``stats``, ``standardize`` (to unit length, as
    ``similarity.l2_normalize`` sums it) and ``update``, in one pass in C. Its six
    statistics (contiguous float64 of the frame's size; ``mean`` and ``m2``, the Welford
    state, take each frame in place) are checked and handed to C once: every frame's
    checks took a tenth of the pass's 45 us."""

    def __init__(self, n0: float, prior_mean: np.ndarray, prior_var: np.ndarray, n0_mean: np.ndarray,
                 n0_var: np.ndarray, mean: np.ndarray, m2: np.ndarray, eps: np.float32) -> None:
        self.arrays = (prior_mean, prior_var, n0_mean, n0_var, mean, m2)
        self.dim = prior_mean.size
        if any(a.dtype != np.float64 or not a.flags.c_contiguous or a.shape != (self.dim,)
               for a in self.arrays):
            raise ValueError("compiled standardize: the statistics must be contiguous float64 of the frame's size")
        self._n0, self._eps = float(n0), float(eps)
        self._at = tuple(_ptr(a) for a in self.arrays)
        self._squares = np.empty(self.dim, np.float32)  # the pass's scratch
        self._sq = _ptr(self._squares)

    def __call__(self, x: np.ndarray, n: int) -> np.ndarray:
        """The float32 frame ``x`` standardized with the statistics of the ``n`` frames
        before it, then learnt from."""
        x = np.ascontiguousarray(x, np.float32)
        if x.shape != (self.dim,):
            raise ValueError("compiled standardize: the frame and the statistics do not agree")
        zu = np.empty(self.dim, np.float32)
        _LIB.intoer_standardize(self.dim, _ptr(x), self._n0, int(n), *self._at, self._eps, _ptr(zu), self._sq)
        return zu


def spans_layout(a: np.ndarray, b: np.ndarray, k: int) -> np.ndarray:
    """``online.spans_layout`` after its sort, in C: the spans ``[a[i], b[i])`` (sorted by
    ``a``, clipped, none empty) joined into runs, ``k`` blockers (-1) between runs."""
    a, b = np.ascontiguousarray(a, np.int64), np.ascontiguousarray(b, np.int64)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError("compiled layout: the spans' starts and ends do not agree")
    cap = int((b - a).sum()) + int(k) * a.size  # the spans' total width bounds their union
    out = np.empty(cap, np.int64)
    total = _LIB.intoer_spans_layout(a.size, _ptr(a), _ptr(b), int(k), _ptr(out), cap)
    if total < 0:
        raise ValueError("compiled layout: the spans are not sorted, clipped and non-empty")
    return out[:total]


def held_layout(held: np.ndarray, width: int, starts: np.ndarray, ends: np.ndarray, k: int, n: int) -> np.ndarray:
    """``online.spans_layout`` of the spans ``[held, held + width)`` of the sorted held
    columns and of the spans ``[starts, ends)`` (any order), in C without sorting the
    held ones."""
    held, a, b = (np.ascontiguousarray(x, np.int64) for x in (held, starts, ends))
    if a.shape != b.shape or a.ndim != 1 or held.ndim != 1:
        raise ValueError("compiled layout: the spans' starts and ends do not agree")
    cap = held.size * int(width) + int(np.maximum(b - a, 0).sum()) + int(k) * (held.size + a.size) + 1
    out = np.empty(cap, np.int64)
    total = _LIB.intoer_held_layout(held.size, _ptr(held), int(width), a.size, _ptr(a), _ptr(b), int(k), int(n),
                                    _ptr(out), cap)
    if total == -2:
        raise MemoryError("compiled layout: out of memory")
    if total == -3:  # checked as C reads them: a numpy pass was a third of this call
        raise ValueError("compiled layout: the held columns are not sorted inside the route")
    if total < 0:
        raise ValueError("compiled layout: the spans do not fit their bound")
    return out[:total]


def quantize16(x: np.ndarray, scale: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """``route_vectors.quantize16`` of float32 ``x`` (times float32 ``scale``) in C."""
    x = np.ascontiguousarray(x, np.float32)
    if scale is not None:
        scale = np.ascontiguousarray(scale, np.float32)
        if scale.shape != x.shape:
            raise ValueError("compiled quantize16: the vector and its scale do not agree")
    q = np.empty(x.size, np.int16)
    s = _LIB.intoer_quantize16(x.size, _ptr(x), None if scale is None else _ptr(scale), _ptr(q))
    return q, float(s)
