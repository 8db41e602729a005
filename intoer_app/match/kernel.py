"""The streaming step's inner loops compiled in C (``_kernel.c``), when the install built them.

One frame of ``stream._step_columns`` in numpy is a few dozen whole-row operations; on
a short route their per-call cost, not the arithmetic, is the frame's time, and a wide
row needs a dozen (P, N) temporaries. The C loop does the same integer arithmetic with
the same tie-breaking in one pass, in place, so the answers are identical
(``tests/test_match_kernel.py``). The route's cosines (``route_vectors.RouteVectors.cos``)
are the other per-frame loop: the C one reads the 8-bit codes once where numpy first
converts them to a float copy; its float sums differ from BLAS's in the last bits.
``pip install`` builds it where a C compiler is
(``setup.py``: optional, so an install without one still succeeds and runs the numpy
step); ``INTOER_KERNEL=numpy`` turns it off.
"""

from __future__ import annotations

import ctypes
import importlib.util
import os

import numpy as np

_I32 = np.int32
_P = ctypes.c_void_p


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
        fn = lib.intoer_step_columns
    except (OSError, AttributeError):
        return None
    fn.restype = ctypes.c_int
    fn.argtypes = [ctypes.c_int, ctypes.c_int64, ctypes.c_int, _P, _P, _P, _P, _P, ctypes.c_int32,
                   _P, _P, _P, _P, _P, _P, _P]
    dot = getattr(lib, "intoer_dot_u8", None)
    if dot is None:
        return None
    dot.restype = None
    dot.argtypes = [_P, ctypes.c_int64, _P, ctypes.c_int64, _P, _P]
    return lib


_LIB = _load()


def available() -> bool:
    """Whether the compiled step is in use (``intoer bench`` reports it)."""
    return _LIB is not None


def _ptr(a: np.ndarray) -> int:
    return a.ctypes.data


def step_columns(m0: np.ndarray, h0: np.ndarray, d: np.ndarray, c: np.ndarray, sc: np.ndarray,
                 switch: int, entry: np.ndarray, pace_cost: np.ndarray,
                 pace_switch: np.ndarray | None) -> tuple[np.ndarray, ...]:
    """``stream._step_columns`` in C, over ``m0`` and ``h0`` in place (they are consumed
    when they are contiguous int32, as the matcher's are)."""
    m = np.ascontiguousarray(m0, _I32)
    h = np.ascontiguousarray(h0, _I32)
    n_p, n = m.shape
    k = sc.shape[1]
    d, c, entry, pace_cost = (np.ascontiguousarray(x, _I32) for x in (d, c, entry, pace_cost))
    sc = np.ascontiguousarray(sc, _I32)
    ps = None if pace_switch is None else np.ascontiguousarray(pace_switch, _I32)
    if any(x.size != n for x in (d, c, entry)) or pace_cost.size != n_p or sc.shape[0] != n_p \
            or (ps is not None and ps.shape != (n_p, n_p)) or h.shape != m.shape:
        raise ValueError("compiled step: the rows' shapes do not agree")
    s_m, s_h, flags, paces = (np.empty((n_p, n), np.uint8) for _ in range(4))
    rc = _LIB.intoer_step_columns(n_p, n, k, _ptr(m), _ptr(h), _ptr(d), _ptr(c), _ptr(sc), int(switch),
                                  _ptr(entry), _ptr(pace_cost), None if ps is None else _ptr(ps),
                                  _ptr(s_m), _ptr(s_h), _ptr(flags), _ptr(paces))
    if rc == -2:
        raise MemoryError("compiled step: out of memory for one tile of columns")
    if rc != 0:
        raise ValueError(f"compiled step: {n_p} paces and {k} steps are out of its range (16, 256)")
    return m, h, s_m, s_h, flags, paces


def dot_u8(rows: np.ndarray, at: np.ndarray | None, w: np.ndarray) -> np.ndarray:
    """``rows[at].astype(float32) @ w`` for (N, D) uint8 ``rows`` (``at`` None: all rows)."""
    rows = np.ascontiguousarray(rows, np.uint8)
    w = np.ascontiguousarray(w, np.float32)
    if rows.ndim != 2 or w.shape != (rows.shape[1],):
        raise ValueError("compiled dot: the rows' and the vector's shapes do not agree")
    idx = None if at is None else np.ascontiguousarray(at, np.int64)
    count = rows.shape[0] if idx is None else idx.size
    if idx is not None and idx.size and (idx.min() < 0 or idx.max() >= rows.shape[0]):
        raise IndexError("compiled dot: a row index is outside the route")
    out = np.empty(count, np.float32)
    _LIB.intoer_dot_u8(_ptr(rows), rows.shape[1], None if idx is None else _ptr(idx), count, _ptr(w), _ptr(out))
    return out
