"""Per-query answers of an evaluation, and the SeqSLAM baseline's own runner.

The shipped matchers are evaluated on the product path (``product_walk.py``: a route
file, ``build_pipeline``, ``run_walk``); ``RunResult`` is the shape ``intoer eval``
scores either way. SeqSLAM keeps a runner of its own here because it is not a product
matcher: no route file holds its preprocessed vectors and no walk uses it. Its frames
are pushed on the evaluation clock (``product_walk.FPS``), skipped frames never.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from intoer_app.evaluation.metrics import GroundTruth, evaluate
from intoer_app.evaluation.product_walk import FPS
from intoer_app.match.result import MatchResult


@dataclass
class RunResult:
    """Per query (original query order): answers in the *kept* route numbering."""

    pred: np.ndarray  # int64, -1 = rejected / skipped
    best: np.ndarray  # int64, -1 = skipped
    scores: np.ndarray  # float64 confidence, 0 for skipped
    kept: np.ndarray  # original db indices of the route frames used
    ms_per_query: float
    matcher: str
    params: dict = field(default_factory=dict)

    def metrics(self, gt: GroundTruth) -> dict:
        """Metrics against ``gt`` (original db numbering; remapped onto ``kept`` here)."""
        return evaluate(self.pred, gt.restrict(self.kept), self.scores, best_index=self.best)

    def pred_original(self) -> np.ndarray:
        """Predictions in the original db numbering (for plots)."""
        return np.where(self.pred >= 0, self.kept[np.clip(self.pred, 0, None)], -1)


def kept_route_frames(n_db: int, db_valid: np.ndarray | None = None,
                      drop: tuple[int, int] | None = None) -> np.ndarray:
    """Original indices of the db frames that make up the route."""
    keep = np.ones(n_db, dtype=bool) if db_valid is None else np.asarray(db_valid, bool).copy()
    if drop is not None:
        keep[max(drop[0], 0):max(drop[1], 0)] = False
    return np.flatnonzero(keep)


def _collect(results: list[MatchResult], valid_idx: np.ndarray, n_q: int, elapsed: float,
             kept: np.ndarray, matcher: str, params: dict) -> RunResult:
    pred = np.full(n_q, -1, np.int64)
    best = np.full(n_q, -1, np.int64)
    scores = np.zeros(n_q, np.float64)
    for q, r in zip(valid_idx, results):
        pred[q] = -1 if r.route_index is None else int(r.route_index)
        best[q] = -1 if r.best_index is None else int(r.best_index)
        scores[q] = float(r.confidence)
    n = max(len(results), 1)
    return RunResult(pred, best, scores, kept, 1000.0 * elapsed / n, matcher, params)


def params_dict(params) -> dict:
    from dataclasses import asdict, is_dataclass

    return asdict(params) if is_dataclass(params) else dict(params or {})


def run_seqslam(db_vec: np.ndarray, query_vec: np.ndarray, params,
                db_valid: np.ndarray | None = None, query_valid: np.ndarray | None = None,
                drop: tuple[int, int] | None = None) -> RunResult:
    """The causal SeqSLAM baseline on :func:`match.seqslam.preprocess` vectors."""
    from intoer_app.match.seqslam import SeqSLAMMatcher

    kept = kept_route_frames(db_vec.shape[0], db_valid, drop)
    matcher = SeqSLAMMatcher(db_vec[kept], params)
    n_q = query_vec.shape[0]
    qv = np.ones(n_q, bool) if query_valid is None else np.asarray(query_valid, bool)
    valid_idx = np.flatnonzero(qv)
    t0 = time.perf_counter()
    results = [matcher.push(query_vec[q], q / FPS) for q in valid_idx]
    elapsed = time.perf_counter() - t0
    return _collect(results, valid_idx, n_q, elapsed, kept, "seqslam", params_dict(params))


def similarity_matrix(db_desc: np.ndarray, query_desc: np.ndarray) -> np.ndarray:
    """(query, db) cosine similarity after centring/scaling each traverse on its own stats.

    For pictures only (it looks at the whole query traverse, which a walk cannot).
    """
    def z(x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, np.float64)
        x = (x - x.mean(axis=0)) / np.maximum(x.std(axis=0), 1e-6)
        return x / np.maximum(np.linalg.norm(x, axis=1, keepdims=True), 1e-12)

    return (z(query_desc) @ z(db_desc).T).astype(np.float32)
