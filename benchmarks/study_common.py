"""Shared pieces of the accuracy studies: data sets, feature loading, one evaluation run.

Every study evaluates through ``intoer_app/evaluation/product_walk.py`` and scores with
``intoer_app.evaluation.metrics``. Studies of the shipped model (:func:`run_app` on an
:class:`AppPair`) take the product path itself, as ``intoer eval``: the route frames
recorded into a route file in one go (a cut part leaves no time hole), the walk
navigated with ``build_pipeline`` + ``run_walk``, 1 frame/s on both clocks. Studies of
descriptors the product does not ship (fp32 features of other cuts, switched-off
standardization: :func:`run`, :func:`run_fixed_stats`, ``AppPair.features``) cannot be
stored in a route file; they run ``product_walk.walk_rows``: the same core, clocks and
skipped frames with an in-memory route.
"""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("INTOER_DATASETS", REPO.parent / "shared" / "datasets"))
GP = DATA / "gardens_point_walking"
NL = DATA / "nordland_seqslam_64x32"
NL_SEG = slice(202, 502)  # 300 frames of Nordland, past the dark start; keeps runs bounded

# name -> (folder, slice of the sorted file list)
SETS = {
    "gp_day_left": (GP / "day_left", slice(None)),
    "gp_day_right": (GP / "day_right", slice(None)),
    "gp_night_right": (GP / "night_right", slice(None)),
    "corridor_ref": (DATA / "corridor" / "ref", slice(None)),
    "corridor_query": (DATA / "corridor" / "query", slice(None)),
    "nl_summer": (NL / "summer", NL_SEG),
    "nl_winter": (NL / "winter", NL_SEG),
}

# pair name -> (db set, query set, GT csv, GT slice fix-up)
PAIRS = {
    "gp_right_vs_left": ("gp_day_left", "gp_day_right", GP / "gt_aligned_pm2.csv"),
    "gp_night_vs_day": ("gp_day_right", "gp_night_right", GP / "gt_aligned_pm2.csv"),
    "gp_night_vs_left": ("gp_day_left", "gp_night_right", GP / "gt_aligned_pm2.csv"),
    "corridor": ("corridor_ref", "corridor_query", DATA / "corridor" / "gt_query_ref.csv"),
    "nordland_300": ("nl_summer", "nl_winter", NL / "gt_winter_summer.csv"),
}


def feature_dir() -> Path:
    env = os.environ.get("INTOER_CACHE_DIR")
    base = Path(env).parent if env else Path.home() / ".cache" / "intoer"
    return base / "study_features"


def ensure_features(names, full: str = "7,10") -> None:
    """Extract missing fp32 features with the build Python (torch lives only there)."""
    missing = [n for n in names if not (feature_dir() / f"{n}.npz").is_file()]
    if not missing:
        return
    py = os.environ.get("INTOER_BUILD_PYTHON", "/tmp/buildvenv/bin/python")
    cmd = ["nice", py, str(REPO / "benchmarks" / "study_features.py"), "--full", full,
           "--out", str(feature_dir())]
    for n in missing:
        cmd += ["--set", n]
    env = dict(os.environ, PYTHONPATH=str(REPO))
    subprocess.run(cmd, check=True, env=env)


def load_features(name: str) -> dict[str, np.ndarray]:
    """Stored features of a set; a file extracted for a longer segment with the same start
    is cut to the set's current length."""
    folder, sl = SETS[name]
    n = len(range(*sl.indices(10**9))) if sl != slice(None) else None
    with np.load(feature_dir() / f"{name}.npz") as z:
        out = {k: z[k] for k in z.files}
    if n is not None:
        for k, v in out.items():
            if k.startswith("pool_") or k == "full":
                out[k] = v[:n]
    return out


def select(feats: dict[str, np.ndarray], blocks: tuple[int, ...], dim: int = 8192) -> np.ndarray:
    """``dim`` values drawn uniformly from the concatenated outputs of ``blocks``.

    Each block's pool is a prefix of a fixed random permutation, so taking a share of each
    pool proportional to the block's size gives a uniform random subset of the
    concatenation (shares rounded; the last block takes the remainder).
    """
    sizes = np.array([int(feats["sizes"][b]) for b in blocks], dtype=np.float64)
    share = np.floor(dim * sizes / sizes.sum()).astype(int)
    share[-1] = dim - share[:-1].sum()
    parts = []
    for b, n in zip(blocks, share):
        pool = feats[f"pool_{b}"]
        if n > pool.shape[1]:
            raise ValueError(f"block {b}: pool holds {pool.shape[1]} values, need {n}")
        parts.append(pool[:, :n])
    return np.concatenate(parts, axis=1).astype(np.float32)


def gt_for(pair: str):
    from intoer_app.evaluation.metrics import GroundTruth, load_gt

    db, q, csv = PAIRS[pair]
    gt = load_gt(csv)
    sl_db, sl_q = SETS[db][1], SETS[q][1]
    if sl_db == slice(None) and sl_q == slice(None):
        return gt
    # a contiguous segment of both traverses: keep its queries and renumber the db
    qi = np.arange(len(gt))[sl_q]
    sub = GroundTruth(gt.lo[qi], gt.hi[qi])
    n_db = int(max(gt.hi.max(), len(gt) - 1)) + 1
    return sub.restrict(np.arange(n_db)[sl_db])


def _score(ans, gt) -> dict:
    m = ans.metrics(gt)
    m["ms_per_query"] = ans.ms_per_frame
    return m


def run(kind: str, db: np.ndarray, q: np.ndarray, gt, params=None, drop=None, valid=None) -> dict:
    """Float rows (GT in their numbering) through ``walk_rows``; metrics plus timing.

    ``valid``: optional (db_valid, query_valid) masks of frames the app would skip;
    ``drop``: db rows [start, end) cut from the route (the rest keeps contiguous times).
    """
    from intoer_app.evaluation.product_walk import walk_rows

    dbv, qv = valid if valid is not None else (None, None)
    return _score(walk_rows(db, q, route_valid=_cut(len(db), dbv, drop), walk_valid=qv, matcher=kind,
                            params=params), gt)


def _cut(n: int, valid, drop) -> np.ndarray:
    keep = np.ones(n, bool) if valid is None else np.asarray(valid, bool).copy()
    if drop is not None:
        keep[max(drop[0], 0):max(drop[1], 0)] = False
    return keep


def overrides(pairs: list[str], defaults) -> dict:
    """KEY=VALUE strings (``--match`` / ``--set`` of the benchmarks) -> fields of
    ``defaults``' dataclass, typed like its defaults (a bool from 1/true/yes)."""
    out = {}
    for kv in pairs:
        k, _, v = kv.partition("=")
        kind = type(getattr(defaults, k))
        if kind is bool:
            out[k] = v.lower() in ("1", "true", "yes")
        elif kind in (tuple, list):
            out[k] = kind(ast.literal_eval(v))
        else:
            out[k] = kind(v)
    return out


def write_json(path: Path, obj) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(obj, indent=1, default=lambda o: o.item() if hasattr(o, "item") else str(o)) + "\n")


def fmt(v, nd: int = 3) -> str:
    return "–" if v is None else (f"{v:.{nd}f}" if isinstance(v, float) else str(v))


if __name__ == "__main__":
    sys.exit("library module; run a benchmarks/study_*.py script")


def app_codes(set_name: str, embedder=None, kind: str = "codes"):
    """The shipped int8 model's uint8 codes (``kind='codes'``) or pre-code floats
    (``kind='float'``) for a traverse, through the eval descriptor cache; sliced like SETS.

    Returns (rows, valid) where invalid rows are frames the navigation core skips.
    """
    from intoer_app.embed.embedder import Embedder
    from intoer_app.embed.quality import frame_problem
    from intoer_app.evaluation.descriptors import folder_rows

    emb = embedder or Embedder()
    folder, sl = SETS[set_name]
    if kind == "codes":
        fn = lambda im: None if frame_problem(im) is not None else emb.embed(im)  # noqa: E731
        mid = emb.manifest_sha256
    else:
        fn = lambda im: None if frame_problem(im) is not None else emb.embed_float(im)  # noqa: E731
        mid = emb.manifest_sha256 + ":float"
    fr = folder_rows(folder, mid, fn, "embed")
    return fr.rows[sl], fr.valid[sl]


@dataclass
class AppPair:
    """A study pair of the shipped model: folders, the SETS frames of each, GT in the
    segment's numbering. ``features`` (db rows, query rows) replaces the shipped codes
    with descriptors the product does not ship (evaluated with ``walk_rows``)."""

    db_set: str
    q_set: str
    gt: object
    embedder: object
    features: tuple[np.ndarray, np.ndarray] | None = None

    def frames(self, name: str) -> tuple[Path, np.ndarray]:
        folder, sl = SETS[name]
        from intoer_app.capture.replay import list_images

        return folder, np.arange(len(list_images(folder)))[sl]

    @property
    def n_db(self) -> int:
        return len(self.frames(self.db_set)[1])

    def rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(db, q, db_valid, q_valid): decoded shipped codes, or ``features``, per frame."""
        dbc, dbv = app_codes(self.db_set, self.embedder)
        qc, qv = app_codes(self.q_set, self.embedder)
        if self.features is not None:
            return (*self.features, dbv, qv)
        return self.embedder.decode(dbc), self.embedder.decode(qc), dbv, qv


def app_pair(pair: str, embedder=None) -> AppPair:
    """A pair on the product path, with the shipped model (codes cached per image)."""
    from intoer_app.embed.embedder import Embedder
    from intoer_app.evaluation.descriptors import cache_dir
    from intoer_app.evaluation.embed_cache import CachedEmbedder

    emb = embedder or Embedder()
    if not isinstance(emb, CachedEmbedder):
        emb = CachedEmbedder(emb, store=cache_dir())
    db_name, q_name, _ = PAIRS[pair]
    return AppPair(db_name, q_name, gt_for(pair), emb)


def run_app(kind: str, pair: AppPair, params=None, drop=None) -> dict:
    """One run of an :class:`AppPair`: the product path (``product_walk``) for the
    shipped codes, ``walk_rows`` for ``features``. ``drop``: db frames [start, end) of
    the segment cut from the route, recorded in one go without them."""
    from intoer_app.evaluation.product_walk import FolderFrames, product_walk

    if pair.features is not None:
        db, q, dbv, qv = pair.rows()
        return run(kind, db, q, pair.gt, params, drop, valid=(dbv, qv))
    db_dir, db_idx = pair.frames(pair.db_set)
    q_dir, q_idx = pair.frames(pair.q_set)
    kept = db_idx[_cut(len(db_idx), None, drop)]
    ans = product_walk(FolderFrames(db_dir, kept.tolist()), FolderFrames(q_dir, q_idx.tolist()),
                       pair.embedder, matcher=kind, params=params, name=pair.db_set)
    ans.route_seq = np.searchsorted(db_idx, ans.route_seq)  # the segment's numbering, as the GT
    return _score(ans, pair.gt)


def run_fixed_stats(kind: str, db, q, gt, params, mean, std, valid=None) -> dict:
    """A matcher with given route statistics (used to switch standardization off:
    mean 0, std 1 and a prior that never fades); not storable, so ``walk_rows``."""
    from intoer_app.evaluation.product_walk import walk_rows

    dbv, qv = valid if valid is not None else (None, None)
    return _score(walk_rows(db, q, route_valid=dbv, walk_valid=qv, matcher=kind, params=params,
                            stats=(np.asarray(mean, np.float32), np.asarray(std, np.float32))), gt)
