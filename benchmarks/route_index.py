"""Which route index proposes where a lost walker may be: recall of the exact top frames,
and time per query against the route's length.

    python benchmarks/route_index.py [--lengths 10000,36000,100000] [--queries 200]

The sparse matcher steps new tracks around the ``index_candidates`` (20) route frames an
index proposes for each frame (``match/online.py``), so the index must hold the frames
the exact cosine ranks first, and must not cost what it saves. Candidates, all over the
same 128 principal-axis projections of the standardized route that the route file
stores (``match/route_vectors.RouteIndex``), one thread each:

- ``pca-exact`` (shipped): every route frame's inner product with the projected query,
  N x 128 values a frame, held in 8 bits (the query in 16) and searched in one compiled
  pass that keeps the top 20 (``RouteVectors.nearest``; before 2026-12-15 floats and
  numpy: N x 128 floats and an argpartition);
- ``faiss-hnsw`` (M 32, efSearch 64), ``faiss-ivf`` (sqrt(N) lists, 8 probed) and
  ``hnswlib`` (M 16, ef 64), where installed (``pip install faiss-cpu hnswlib``: they
  are not dependencies of intoer, and are skipped, saying so, when missing).

Recall: the share of the exact top 5 (standardized cosine over every route frame, from
the 8-bit codes: ``RouteVectors.cos``) among a candidate's top 20, on real pairs (Gardens
Point day_right and night_right on day_left, Nordland winter on summer), the queries
standardized causally as the matcher does. Time: routes tiled and perturbed from the
real Nordland summer codes (as ``intoer bench``), walked by the winter frames.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from intoer_app.commands.bench import _codes  # noqa: E402
from intoer_app.embed.embedder import Embedder  # noqa: E402
from intoer_app.evaluation import bench as B  # noqa: E402
from intoer_app.match.route_vectors import CodeMap, RouteVectors  # noqa: E402
from intoer_app.match.similarity import RunningStandardizer  # noqa: E402
from intoer_app.route.store import route_statistics  # noqa: E402

DATA = Path(__file__).resolve().parents[2] / "shared" / "datasets"
TOP_EXACT, TOP_INDEX = 5, 20


def _pca_exact(rv: RouteVectors):
    def search(zq: np.ndarray) -> np.ndarray:
        return rv.nearest(zq, TOP_INDEX)
    return search, 0.0, rv.index_bytes


def _faiss(rv: RouteVectors, kind: str):
    import faiss

    faiss.omp_set_num_threads(1)
    x = np.ascontiguousarray(rv.index, np.float32)
    d = x.shape[1]
    t0 = time.perf_counter()
    if kind == "hnsw":
        index = faiss.IndexHNSWFlat(d, 32, faiss.METRIC_INNER_PRODUCT)
        index.hnsw.efSearch = 64
    else:
        nlist = max(1, int(np.sqrt(len(x))))
        index = faiss.IndexIVFFlat(faiss.IndexFlatIP(d), d, nlist, faiss.METRIC_INNER_PRODUCT)
        index.train(x)
        index.nprobe = 8
    index.add(x)
    build = time.perf_counter() - t0

    def search(zq: np.ndarray) -> np.ndarray:
        _, ids = index.search(rv.project(zq)[None].astype(np.float32), TOP_INDEX)
        return ids[0][ids[0] >= 0]
    return search, build, int(faiss.serialize_index(index).nbytes)


def _hnswlib(rv: RouteVectors):
    import hnswlib

    x = np.ascontiguousarray(rv.index, np.float32)
    t0 = time.perf_counter()
    index = hnswlib.Index(space="ip", dim=x.shape[1])
    index.init_index(max_elements=len(x), ef_construction=200, M=16)
    index.set_num_threads(1)
    index.add_items(x)
    index.set_ef(64)
    build = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        index.save_index(str(Path(tmp) / "index.bin"))
        nbytes = (Path(tmp) / "index.bin").stat().st_size

    def search(zq: np.ndarray) -> np.ndarray:
        ids, _ = index.knn_query(rv.project(zq)[None].astype(np.float32), k=min(TOP_INDEX, len(x)))
        return ids[0].astype(np.int64)
    return search, build, nbytes


# name -> (index builder, module it needs, what pip installs it from; None: no library)
CANDIDATES = {"pca-exact": (_pca_exact, None, None),
              "faiss-hnsw": (lambda rv: _faiss(rv, "hnsw"), "faiss", "faiss-cpu"),
              "faiss-ivf": (lambda rv: _faiss(rv, "ivf"), "faiss", "faiss-cpu"),
              "hnswlib": (_hnswlib, "hnswlib", "hnswlib")}


def available() -> dict:
    """The candidates whose library imports; a line on stderr for each that does not."""
    out = {}
    for name, (make, module, package) in CANDIDATES.items():
        if module is not None:
            try:
                __import__(module)
            except ImportError:
                print(f"{name}: skipped, {module} is not installed (pip install {package})", file=sys.stderr)
                continue
        out[name] = make
    return out


def route_vectors(codes: np.ndarray, emb, stats_from: np.ndarray | None = None):
    """The matcher's route from 8-bit codes, and its statistics (from ``stats_from``'s
    decoded rows: a tiled route's are its tile's)."""
    mean, std = route_statistics(emb.decode(codes if stats_from is None else stats_from))
    return RouteVectors(codes, mean, std, CodeMap.of(emb.decode, emb.dim)), mean, std


def standardized_queries(codes: np.ndarray, mean: np.ndarray, std: np.ndarray, emb, n: int) -> list[np.ndarray]:
    """``n`` query frames evenly spaced along the walk, each standardized causally (the
    walk's frames before it, with the route's statistics as the prior:
    ``RunningStandardizer``, as the matcher does), unit length."""
    run = RunningStandardizer(mean, std, 10.0)
    z = [run.push(np.asarray(emb.decode(c[None])[0], np.float32)) for c in codes]
    return [z[i] for i in np.unique(np.linspace(0, len(z) - 1, min(n, len(z))).astype(int))]


def recall_table(emb, cands: dict, n_queries: int) -> None:
    gp, nl = DATA / "gardens_point_walking", DATA / "nordland_seqslam_64x32"
    pairs = [("GP day_right / day_left", gp / "day_left", gp / "day_right"),
             ("GP night_right / day_left", gp / "day_left", gp / "night_right"),
             ("Nordland winter / summer", nl / "summer", nl / "winter")]
    print(f"recall of the exact top {TOP_EXACT} among the top {TOP_INDEX} ({n_queries} queries a pair at most)")
    print(f"{'pair':28s} " + " ".join(f"{c:>11s}" for c in cands))
    for label, route_dir, walk_dir in pairs:
        if not route_dir.is_dir() or not walk_dir.is_dir():
            print(f"{label}: skipped, {route_dir} or {walk_dir} not found", file=sys.stderr)
            continue
        rv, mean, std = route_vectors(_codes(route_dir, emb), emb)
        queries = standardized_queries(_codes(walk_dir, emb), mean, std, emb, n_queries)
        exact = [set(np.argsort(-rv.cos(z))[:TOP_EXACT].tolist()) for z in queries]
        row = []
        for make in cands.values():
            search, _, _ = make(rv)
            hits = [len(e & set(search(z).tolist())) / TOP_EXACT for e, z in zip(exact, queries)]
            row.append(float(np.mean(hits)))
        print(f"{label:28s} " + " ".join(f"{r:11.3f}" for r in row), flush=True)


def time_table(emb, cands: dict, lengths: list[int], n_queries: int) -> None:
    nl = DATA / "nordland_seqslam_64x32"
    tile, walk = _codes(nl / "summer", emb), _codes(nl / "winter", emb)
    print(f"\nms per query (p50, {n_queries} queries, one thread) / build s / index MB, routes tiled from "
          f"{len(tile)} real Nordland summer codes")
    print(f"{'frames':>8s} " + " ".join(f"{c:>22s}" for c in cands))
    for n in lengths:  # the index is built when the recording finishes (the build column)
        codes = np.concatenate(list(B.tiled_codes(tile, n)))
        rv, mean, std = route_vectors(codes, emb, stats_from=tile)
        queries = standardized_queries(walk, mean, std, emb, n_queries)
        cells = []
        for make in cands.values():
            search, build, nbytes = make(rv)
            ms = []
            for z in queries:
                t0 = time.perf_counter()
                search(z)
                ms.append(1000.0 * (time.perf_counter() - t0))
            size = f"{nbytes / 1e6:.0f}"
            cells.append(f"{np.median(ms):7.3f} / {build:5.1f} / {size:>4s}")
        print(f"{n:8d} " + " ".join(f"{c:>22s}" for c in cells), flush=True)
        del codes, rv


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lengths", default="10000,36000,100000")
    ap.add_argument("--queries", type=int, default=200)
    a = ap.parse_args(argv)
    if not DATA.is_dir():
        print(f"datasets not found at {DATA}; nothing to measure", file=sys.stderr)
        return 2
    emb = Embedder(threads=1)
    cands = available()
    recall_table(emb, cands, a.queries)
    time_table(emb, cands, [int(v) for v in a.lengths.split(",")], a.queries)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
