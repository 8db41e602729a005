"""Localization metrics on plain arrays (seed 002 Eq. 1-3, Table 4), pure and deterministic.

Conventions (every number in docs/accuracy.md uses these):

* Ground truth: for query ``q`` the true route frames are ``lo[q]..hi[q]`` inclusive;
  ``lo = hi = -1`` means the query has no true match (off route).
* Prediction: ``pred_index[q]`` is the matched route frame, ``-1`` when the matcher
  rejected the frame (off route / not confident).
* Counting (seed 002 Eq. 1-3): matched inside ``[lo, hi]`` = TP; matched outside, or
  matched where GT is -1 = FP; rejected where a true match exists = FN; rejected where
  GT is -1 = TN. A wrong match on a query that has a true match is an FP only (it is a
  wrong confident cue, the failure that matters), so recall = TP / (TP + FN).
* Sweeps (``recall_at_100p``, ``auc_pr``, ``max_f1``): a confidence threshold ``t`` is
  swept over ``scores``; frame ``q`` is accepted when ``pred_index[q] >= 0`` and
  ``scores[q] >= t`` (frames the matcher rejected stay rejected). Equal scores are
  accepted together. ``auc_pr`` is the step-wise average precision
  ``sum_i (R_i - R_{i-1}) * P_i`` over the distinct thresholds, starting at recall 0.
* Index error: for a matched frame with a true match, the distance from the predicted
  index to the *nearest* index of ``[lo, hi]`` (0 inside the range). ``mean_index_error``
  averages it over matched frames with a true match. ``precision_within_5`` (seed 002
  Table 4) is the fraction of *all* matched frames whose index error is < 5; a match on a
  query without a true match counts as an error >= 5.
* ``recall_at_1``: fraction of queries with a true match whose single-frame nearest
  neighbour (``best_index``, never thresholded) lies in ``[lo, hi]``.

Metrics that cannot be computed (no scores, no matched frames, no query with a match)
are ``None`` so that JSON output stays valid.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from intoer_app.errors import ConfigError


class GroundTruthError(ConfigError):
    """A ground-truth CSV is missing, malformed, or does not fit the query sequence."""


@dataclass(frozen=True)
class GroundTruth:
    """Inclusive true route-index ranges per query; ``-1`` in both = no true match."""

    lo: np.ndarray
    hi: np.ndarray

    def __post_init__(self) -> None:
        if self.lo.shape != self.hi.shape or self.lo.ndim != 1:
            raise ValueError("GroundTruth lo/hi must be 1-D arrays of equal length")

    def __len__(self) -> int:
        return int(self.lo.shape[0])

    @property
    def has_match(self) -> np.ndarray:
        return self.lo >= 0

    def contains(self, index: np.ndarray) -> np.ndarray:
        """Per query: is ``index[q]`` a true match (False where GT is -1 or index is -1)?"""
        index = np.asarray(index)
        return self.has_match & (index >= 0) & (index >= self.lo) & (index <= self.hi)

    def index_error(self, index: np.ndarray) -> np.ndarray:
        """Distance from ``index[q]`` to the nearest true index (0 inside the range).

        Undefined (``nan``) where GT is -1 or ``index[q]`` is -1.
        """
        index = np.asarray(index, dtype=np.int64)
        err = np.maximum(self.lo - index, 0) + np.maximum(index - self.hi, 0)
        return np.where(self.has_match & (index >= 0), err.astype(np.float64), np.nan)

    def restrict(self, kept: np.ndarray) -> "GroundTruth":
        """GT against a route made of route frames ``kept`` (sorted original indices).

        Route frame ``kept[j]`` becomes index ``j``. A range with no kept frame inside
        becomes -1 (the query has no true match any more); a partly kept range shrinks to
        the kept frames (ranges are contiguous in the new numbering because ``kept`` is
        sorted).
        """
        kept = np.asarray(kept, dtype=np.int64)
        if kept.ndim != 1 or np.any(np.diff(kept) <= 0):
            raise ValueError("kept route frames must be sorted and unique")
        lo = np.searchsorted(kept, self.lo, side="left")
        hi = np.searchsorted(kept, self.hi, side="right") - 1
        gone = (~self.has_match) | (lo > hi)
        return GroundTruth(np.where(gone, -1, lo).astype(np.int64),
                           np.where(gone, -1, hi).astype(np.int64))

    def drop_db(self, start: int, end: int, n_db: int | None = None) -> "GroundTruth":
        """GT after removing route frames ``[start, end)`` and renumbering the rest."""
        if not 0 <= start <= end:
            raise ValueError(f"bad drop range {start}:{end}")
        top = int(max(self.hi.max(initial=-1) + 1, end) if n_db is None else n_db)
        kept = np.r_[np.arange(0, min(start, top)), np.arange(end, top)]
        return self.restrict(kept)


def load_gt(path: str | Path) -> GroundTruth:
    """Read ``query_index,db_index_lo,db_index_hi`` rows (header optional, 0-based).

    Query indices must be exactly 0..n-1 in order so the rows line up with the sorted
    query folder; anything else is a :class:`GroundTruthError` naming the file and line.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise GroundTruthError(f"{path}: cannot read ground truth ({exc.strerror})") from None
    rows: list[tuple[int, int]] = []
    for lineno, row in enumerate(csv.reader(text.splitlines()), start=1):
        if not row or not "".join(row).strip() or row[0].lstrip().startswith("#"):
            continue
        if lineno == 1 and not row[0].strip().lstrip("-").isdigit():
            continue  # header
        if len(row) != 3:
            raise GroundTruthError(f"{path}:{lineno}: expected 3 columns "
                                   f"query_index,db_index_lo,db_index_hi, got {len(row)}")
        try:
            q, lo, hi = (int(v) for v in row)
        except ValueError:
            raise GroundTruthError(f"{path}:{lineno}: non-integer value in {row!r}") from None
        if q != len(rows):
            raise GroundTruthError(f"{path}:{lineno}: query_index {q}, expected {len(rows)} "
                                   "(rows must be 0..n-1 in order)")
        if (lo == -1) != (hi == -1) or (lo >= 0 and hi < lo) or lo < -1:
            raise GroundTruthError(f"{path}:{lineno}: bad range {lo},{hi} "
                                   "(need 0 <= lo <= hi, or -1,-1 for no match)")
        rows.append((lo, hi))
    if not rows:
        raise GroundTruthError(f"{path}: no ground-truth rows")
    arr = np.asarray(rows, dtype=np.int64)
    return GroundTruth(arr[:, 0].copy(), arr[:, 1].copy())


def _ratio(num: float, den: float) -> float | None:
    return float(num) / float(den) if den > 0 else None


def _f1(p: float | None, r: float | None) -> float | None:
    if p is None or r is None:
        return None
    return 2 * p * r / (p + r) if p + r > 0 else 0.0


def pr_curve(pred_index: np.ndarray, gt: GroundTruth, scores: np.ndarray) -> dict[str, np.ndarray]:
    """Precision/recall at every distinct threshold, highest threshold first.

    Returns arrays ``threshold``, ``precision``, ``recall`` (one entry per distinct score of
    an accepted-able frame). Empty arrays when the matcher matched nothing.
    """
    pred_index = np.asarray(pred_index)
    scores = np.asarray(scores, dtype=np.float64)
    cand = pred_index >= 0
    correct = gt.contains(pred_index)
    n_pos = int(gt.has_match.sum())
    order = np.argsort(-scores[cand], kind="stable")
    s = scores[cand][order]
    c = correct[cand][order].astype(np.int64)
    hm = gt.has_match[cand][order].astype(np.int64)
    if s.size == 0:
        empty = np.zeros(0)
        return {"threshold": empty, "precision": empty, "recall": empty}
    last = np.r_[np.nonzero(np.diff(s))[0], s.size - 1]  # last item of each tie group
    tp = np.cumsum(c)[last]
    acc = (last + 1).astype(np.int64)
    fp = acc - tp
    # FN: frames with a true match not accepted at this threshold
    fn = n_pos - np.cumsum(hm)[last]
    precision = tp / np.maximum(tp + fp, 1)
    recall = np.where(tp + fn > 0, tp / np.maximum(tp + fn, 1), 0.0)
    return {"threshold": s[last], "precision": precision.astype(np.float64),
            "recall": recall.astype(np.float64)}


def evaluate(pred_index: np.ndarray, gt: GroundTruth, scores: np.ndarray | None = None,
             best_index: np.ndarray | None = None) -> dict[str, float | int | None]:
    """All localization metrics for one run; see the module docstring for definitions.

    ``best_index`` (single-frame nearest neighbour per query) feeds ``recall_at_1``; when
    omitted, ``pred_index`` is used instead (rejected frames then count as misses).
    """
    pred_index = np.asarray(pred_index, dtype=np.int64)
    if pred_index.shape != (len(gt),):
        raise GroundTruthError(f"ground truth has {len(gt)} queries but the run has "
                               f"{pred_index.shape[0] if pred_index.ndim else 0}")
    matched = pred_index >= 0
    correct = gt.contains(pred_index)
    has = gt.has_match
    tp = int(correct.sum())
    fp = int((matched & ~correct).sum())
    fn = int((~matched & has).sum())
    tn = int((~matched & ~has).sum())
    precision = _ratio(tp, tp + fp)
    recall = _ratio(tp, tp + fn)

    top1 = pred_index if best_index is None else np.asarray(best_index, dtype=np.int64)
    if top1.shape != pred_index.shape:
        raise ValueError("best_index must have one entry per query")
    recall_at_1 = _ratio(int(gt.contains(top1).sum()), int(has.sum()))

    err = gt.index_error(pred_index)
    with_match = matched & has
    mean_err = float(np.mean(err[with_match])) if with_match.any() else None
    within5 = _ratio(int((with_match & (np.nan_to_num(err, nan=np.inf) < 5)).sum()),
                     int(matched.sum()))

    out: dict[str, float | int | None] = {
        "precision": precision, "recall": recall, "f1": _f1(precision, recall),
        "recall_at_1": recall_at_1, "recall_at_100p": None, "auc_pr": None, "max_f1": None,
        "mean_index_error": mean_err, "precision_within_5": within5,
        "n_queries": int(len(gt)), "n_matched": int(matched.sum()),
        "n_with_match": int(has.sum()), "tp": tp, "fp": fp, "fn": fn, "tn": tn,
    }
    if scores is not None:
        scores = np.asarray(scores, dtype=np.float64)
        if scores.shape != pred_index.shape:
            raise ValueError("scores must have one entry per query")
        curve = pr_curve(pred_index, gt, scores)
        p, r = curve["precision"], curve["recall"]
        if p.size:
            exact = p >= 1.0
            out["recall_at_100p"] = float(r[exact].max()) if exact.any() else 0.0
            out["auc_pr"] = float(np.sum(np.diff(np.r_[0.0, r]) * p))
            f1s = np.where(p + r > 0, 2 * p * r / np.maximum(p + r, 1e-300), 0.0)
            out["max_f1"] = float(f1s.max())
        elif int(has.sum()) > 0:
            out.update(recall_at_100p=0.0, auc_pr=0.0, max_f1=0.0)
    return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in out.items()}
