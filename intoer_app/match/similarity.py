"""Per-traverse standardization (seed 004 Eq. 5) and the distances the graph is built from.

Why standardize: raw ConvNet activations share a large common component (every image
"looks like an image"), so plain cosine similarities crowd together near 1. Subtracting
each traverse's own mean and dividing by its own std removes that common part, and
doing it separately per traverse also removes most of a global day/night or summer/winter
shift (seed 004 Sec. 3.3).

Route side: the route is known in advance, so its mean/std over the whole route are
stored in the route file and used as is.

Query side: a live walk cannot know its future, so the query mean/std are running
statistics (Welford) over the frames seen *before* the current one. At the start of a
walk there are too few frames to estimate 8192 variances, so the running estimate is
blended with a prior: the route's own mean/std counted as ``prior_frames`` pseudo-frames.
After n real frames the prior has weight n0 / (n0 + n), so it fades out on its own; with
the default n0 = 10 it weighs a half after 10 frames and a tenth after 90. The route's
statistics are the best guess before the walk says anything (same place, same camera)
and, unlike zero-mean/unit-std, they already remove the common image component.

Units: ``cos`` in [-1, 1] is the cosine similarity of the L2-normalized standardized
vectors; the distance (graph cost) is ``d = 1 - cos`` in [0, 2] (0 = identical
direction, ~1 = unrelated frames). The paper's cost 1/cos is undefined at cos <= 0,
which standardized descriptors reach for most non-matching pairs; 1 - cos is monotone
in cos like it and bounded.
"""

from __future__ import annotations

import numpy as np

from intoer_app.match import kernel

_EPS = 1e-6
_EPS32 = np.float32(_EPS)  # what np.maximum(float32 std, _EPS) compares with


def l2_normalize(x: np.ndarray) -> np.ndarray:
    """Rows scaled to unit length (zero rows stay zero)."""
    x = np.asarray(x, dtype=np.float32)
    n = np.linalg.norm(x, axis=-1, keepdims=True)
    return x / np.maximum(n, _EPS)


def standardize(x: np.ndarray, mean: np.ndarray, std: np.ndarray) -> np.ndarray:
    """Eq. 5 of seed 004: ``(x - mean) / std``, then L2 rows (ready for cosine)."""
    z = (np.asarray(x, np.float32) - mean) / np.maximum(std, _EPS)
    return l2_normalize(z)


def route_stats(route_desc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and std per dimension over the whole route (what the route file stores)."""
    r = np.asarray(route_desc, np.float64)
    return r.mean(axis=0).astype(np.float32), r.std(axis=0).astype(np.float32)


class RunningStandardizer:
    """Causal query-side standardizer: Welford running mean/variance plus a fading prior.

    ``push(x)`` standardizes ``x`` with the statistics of the frames pushed *before* it
    (blended with the prior), then adds ``x`` to them. The output for a frame therefore
    never depends on later frames.
    """

    def __init__(self, prior_mean: np.ndarray, prior_std: np.ndarray, prior_frames: float = 10.0):
        self.prior_mean = np.asarray(prior_mean, np.float64)
        self.prior_var = np.asarray(prior_std, np.float64) ** 2
        self.n0 = float(prior_frames)
        # the prior's sums, the same every frame (each frame's arithmetic is unchanged)
        self._n0_mean = self.n0 * self.prior_mean
        self._n0_var = self.n0 * self.prior_var
        self.n = 0
        self._mean = np.zeros_like(self.prior_mean)
        self._m2 = np.zeros_like(self.prior_mean)
        self._kernel: kernel.Standardizer | None = None  # the compiled pass, pointed at these once

    def stats(self) -> tuple[np.ndarray, np.ndarray]:
        """Current (mean, std): pooled prior pseudo-frames and real frames.

        Pooling treats the prior as n0 frames with mean ``prior_mean`` and variance
        ``prior_var``; the pooled variance includes the between-group term, so a query
        whose mean has drifted away from the route's is not under-dispersed. Computed
        in place, in the order of ``(n0 m0 + n m) (1 / (n0 + n))`` and
        ``n0 v0 + M2 + (m - m0)^2 n0 n (1 / (n0 + n))``: one frame's statistics are 8192
        values of a dozen operations, about a tenth of a frame's matching on a short
        route.
        """
        n, n0 = self.n, self.n0
        if n == 0:
            return self.prior_mean.astype(np.float32), np.sqrt(self.prior_var).astype(np.float32)
        if n0 == 0:
            var = self._m2 / n
            return self._mean.astype(np.float32), np.sqrt(var).astype(np.float32)
        inv_tot = 1.0 / (n0 + n)  # one division, then products (divisions were a third of a frame's pass)
        mean = np.multiply(self._mean, n)
        np.add(self._n0_mean, mean, out=mean)
        mean *= inv_tot
        between = np.subtract(self._mean, self.prior_mean)
        np.square(between, out=between)
        between *= n0
        between *= n
        between *= inv_tot
        m2 = np.add(self._n0_var, self._m2)
        m2 += between
        m2 *= inv_tot
        np.sqrt(m2, out=m2)
        return mean.astype(np.float32), m2.astype(np.float32)

    def update(self, x: np.ndarray) -> None:
        """Welford's update with one frame."""
        x = np.asarray(x, np.float64)
        self.n += 1
        d = x - self._mean
        self._mean += d * (1.0 / self.n)
        after = np.subtract(x, self._mean)
        after *= d
        self._m2 += after

    def push(self, x: np.ndarray) -> np.ndarray:
        """Standardize ``x`` with past frames only (L2-normalized), then learn from it.
        With the compiled loops, the statistics, the standardization and the update are
        one pass over the frame (``kernel.Standardizer``, the same bits): in numpy they are
        two dozen passes over 8192 values, 0.1-0.2 ms of a frame."""
        if kernel.available() and isinstance(x, np.ndarray) and x.dtype == np.float32 and x.ndim == 1:
            k = self._kernel
            if k is None or k.arrays[4] is not self._mean or k.arrays[5] is not self._m2:
                k = self._kernel = kernel.Standardizer(self.n0, self.prior_mean, self.prior_var, self._n0_mean,
                                                       self._n0_var, self._mean, self._m2, _EPS32)
            z = k(x, self.n)
            self.n += 1
            return z
        mean, std = self.stats()
        z = standardize(x[None, :], mean, std)[0]
        self.update(x)
        return z


def cosine_distance(query_z: np.ndarray, route_z: np.ndarray) -> np.ndarray:
    """``1 - cos`` for L2-normalized rows: (T, D) x (N, D) -> (T, N) in [0, 2]."""
    q = np.atleast_2d(query_z)
    return np.clip(1.0 - q @ route_z.T, 0.0, 2.0).astype(np.float32)


def distance_matrix(
    query_desc: np.ndarray,
    route_desc: np.ndarray,
    route_mean: np.ndarray,
    route_std: np.ndarray,
    prior_frames: float = 10.0,
) -> np.ndarray:
    """Offline (T, N) ``1 - cos`` matrix with the same causal query standardization the
    online matcher uses, so offline and online see identical distances."""
    rz = standardize(route_desc, route_mean, route_std)
    st = RunningStandardizer(route_mean, route_std, prior_frames)
    qz = np.stack([st.push(x) for x in np.asarray(query_desc, np.float32)])
    return cosine_distance(qz, rz)


def novelty(prev_z: np.ndarray | None, z: np.ndarray, still_cosine: float) -> float:
    """How much new evidence a query frame brings after the one before it: 1 while the
    two (L2-normalized, standardized) differ more than ``still_cosine``, falling to 0
    for an identical frame. A camera that does not move -- a walker waiting at a
    crossing, a dark or featureless stretch -- repeats one view, and a repeat is not a
    second independent look at the route."""
    if prev_z is None or still_cosine >= 1.0:
        return 1.0
    cos = float(np.dot(prev_z, z))
    return min(max((1.0 - cos) / (1.0 - still_cosine), 0.0), 1.0)  # np.clip's value, without its call


def standing(z: np.ndarray, before: np.ndarray | None, further: np.ndarray | None, drift: float) -> bool:
    """Does a frame that repeats its view come from a camera standing still? The view a
    baseline before (``before``) and two baselines before (``further``) both differ
    from this one only by the camera's noise when it stands, so the older one differs
    no more (up to ``drift`` times as much); a camera moving over featureless ground
    sees its view drift: twice the time, more change. A standing camera's repeats then
    hold the walker where they are, while a moving one's stay free to walk on
    (``FlowParams.standing_drift``). In the dark the view is mostly noise whether the
    camera moves or not, and the test cannot tell: why that setting ships off."""
    if before is None or further is None or drift <= 0.0:
        return False
    return 1.0 - float(np.dot(further, z)) <= drift * (1.0 - float(np.dot(before, z)))


def novelty_weights(query_z: np.ndarray, still_cosine: float) -> np.ndarray:
    """``novelty`` of every frame of a standardized query sequence (T,)."""
    prev = [None] + list(query_z[:-1])
    return np.array([novelty(a, b, still_cosine) for a, b in zip(prev, query_z)], np.float64)


def discount_evidence(row: np.ndarray, hidden_cost: float, weight: float | np.ndarray) -> np.ndarray:
    """A cost row (or rows, with one weight per row) whose evidence counts ``weight``
    (0..1): every distance moves towards the hidden cost, where "matched" and "off
    route" cost the same."""
    w = np.asarray(weight, np.float64)
    if np.all(w >= 1.0):
        return row
    if w.ndim:
        w = w[:, None]
    # the gap in the row's own precision, the rest in double: numpy 2's order (its
    # Python-float rule), written out so that numpy 1 and the compiled pass agree
    gap = (row.dtype.type(hidden_cost) - row).astype(np.float64)
    return (hidden_cost - gap * w).astype(row.dtype)
