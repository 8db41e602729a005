"""Accuracy and speed of the matchers on the public datasets, with the shipped defaults.

    python benchmarks/match_accuracy.py [--kind online] [--pairs gp_dr_dl,...] [--c 0.95]

Descriptors come from the shipped embedder (``intoer_app.embed.embedder.Embedder``):
uint8 codes per image, cached by ``intoer_app.evaluation.descriptors`` (first run embeds
every image, later runs read the cache), then ``decode`` -> float32, exactly what a route
file and a live walk give the matcher. The route mean/std are over the decoded route.
Metrics: ``intoer_app.evaluation.metrics.evaluate`` (seed 002 Eq. 1-3) at the shipped
operating point; ``P@R.8`` is the best precision on the confidence-ranked PR curve at
recall >= 0.80 and ``conf`` the confidence threshold that gives it. ms/query is the
matcher's own time per pushed frame (embedding excluded).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import study_common as sc
from intoer_app.embed.embedder import Embedder
from intoer_app.embed.quality import FrameError
from intoer_app.evaluation.descriptors import folder_rows
from intoer_app.evaluation.metrics import evaluate, load_gt, pr_curve
from intoer_app.match import FlowParams, make_matcher
from intoer_app.match.similarity import route_stats

DATA = Path(__file__).resolve().parents[2] / "shared" / "datasets"
GP, COR, NL = "gardens_point_walking", "corridor", "nordland_seqslam_64x32"
# name: (db folder, query folder, gt file, db frames kept (None = all), target)
PAIRS = {
    "gp_dr_dl": (f"{GP}/day_left", f"{GP}/day_right", f"{GP}/gt_aligned_pm2.csv", None, "F1>=0.95"),
    "gp_nr_dr": (f"{GP}/day_right", f"{GP}/night_right", f"{GP}/gt_aligned_pm2.csv", None, "F1>=0.95"),
    "gp_nr_dl": (f"{GP}/day_left", f"{GP}/night_right", f"{GP}/gt_aligned_pm2.csv", None, "F1>=0.85"),
    "off_dr": (f"{GP}/day_left", f"{GP}/day_right", f"{GP}/gt_offroute_db_first100.csv", 100, "P>=0.97@R>=0.80"),
    "off_nr": (f"{GP}/day_left", f"{GP}/night_right", f"{GP}/gt_offroute_db_first100.csv", 100, "P>=0.97@R>=0.80"),
    "corridor": (f"{COR}/ref", f"{COR}/query", f"{COR}/gt_query_ref.csv", None, "F1>=0.95"),
    "nordland": (f"{NL}/summer", f"{NL}/winter", f"{NL}/gt_winter_summer.csv", None, "F1>=0.90"),
    # seed 002 Fig. 18: the first third of the database removed (a tuple = db frames kept)
    "nordland_drop_third": (f"{NL}/summer", f"{NL}/winter", f"{NL}/gt_winter_summer.csv", (596, None),
                            "P>=0.97@R>=0.80"),
}


def decoded(embedder: Embedder, folder: str) -> tuple[np.ndarray, np.ndarray]:
    """Decoded descriptors and the valid mask (frames the embedder refuses, e.g. too dark
    in a Nordland tunnel, are skipped as the navigation core skips them)."""

    def row_of(image: np.ndarray) -> np.ndarray | None:
        try:
            return embedder.embed(image)
        except FrameError:
            return None

    rows = folder_rows(DATA / folder, embedder.manifest_sha256, row_of, label="embed")
    return embedder.decode(rows.rows), rows.valid


def run_pair(embedder: Embedder, name: str, kind: str, params: FlowParams) -> dict:
    db, q, gt_file, keep, target = PAIRS[name]
    route, rvalid = decoded(embedder, db)
    kept = slice(*keep) if isinstance(keep, tuple) else slice(0, keep)
    route, rvalid = route[kept], rvalid[kept]
    query, qvalid = decoded(embedder, q)
    mean, std = route_stats(route[rvalid])
    route = np.where(rvalid[:, None], route, mean)  # a skipped route frame: standardizes to 0, never matches
    t0 = time.perf_counter()
    matcher = make_matcher(kind, route, mean, std, params)
    pred = np.full(len(query), -1)
    conf = np.zeros(len(query))
    best = np.full(len(query), -1)
    if kind == "offline":
        res = matcher.run(query[qvalid])
    else:
        res = [matcher.push(x) for x in query[qvalid]]
    ms = (time.perf_counter() - t0) * 1000 / max(len(res), 1)
    idx = np.flatnonzero(qvalid)
    pred[idx] = [-1 if r.route_index is None else r.route_index for r in res]
    conf[idx] = [r.confidence for r in res]
    best[idx] = [r.best_index for r in res]
    gt = load_gt(DATA / gt_file)
    if isinstance(keep, tuple):
        gt = gt.drop_db(0, keep[0])
    m = evaluate(pred, gt, scores=conf, best_index=best)
    curve = pr_curve(pred, gt, conf)
    ok = curve["recall"] >= 0.80
    m["p_at_r80"] = float(curve["precision"][ok].max()) if ok.any() else 0.0
    m["thr_at_r80"] = float(curve["threshold"][ok][np.argmax(curve["precision"][ok])]) if ok.any() else float("nan")
    return {"pair": name, "N": len(route), "c": getattr(matcher, "c", float("nan")), "ms": ms,
            "target": target, **m}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[1])
    ap.add_argument("--kind", default="online", choices=["online", "offline", "single"])
    ap.add_argument("--pairs", default=",".join(PAIRS))
    ap.add_argument("--c", default=None, help="fixed hidden cost (default: the shipped 'auto')")
    ap.add_argument("--window", type=int, default=None)
    ap.add_argument("--solver", default=None, choices=["ortools", "dp"])
    ap.add_argument("--still-cosine", type=float, default=None,
                    help="FlowParams.still_cosine (study (h); 1 = every frame counts)")
    ap.add_argument("--match", action="append", default=[], metavar="KEY=VALUE",
                    help="override any FlowParams field, e.g. entry_prior=0 (study (i))")
    a = ap.parse_args(argv)
    if not DATA.is_dir():
        print(f"datasets not found at {DATA}; nothing to measure", file=sys.stderr)
        return 2
    params = FlowParams()
    if a.c is not None:
        params = params.with_(c=float(a.c))
    if a.window is not None:
        params = params.with_(window=a.window)
    if a.solver is not None:
        params = params.with_(solver=a.solver)
    if a.still_cosine is not None:
        params = params.with_(still_cosine=a.still_cosine)
    params = params.with_(**sc.overrides(a.match, params))
    emb = Embedder()
    print(f"kind={a.kind} params={params} model={emb.manifest_sha256[:12]}")
    print(f"{'pair':10s} {'N':>5s} {'c':>6s} {'P':>6s} {'R':>6s} {'F1':>6s} {'R@1':>6s} {'maxF1':>6s} {'P@R.8':>6s} {'conf':>5s} {'ms/q':>7s}  target")
    for name in a.pairs.split(","):
        r = run_pair(emb, name, a.kind, params)
        f = lambda v: f"{v:6.3f}" if isinstance(v, float) else f"{'-':>6s}"  # noqa: E731
        print(f"{r['pair']:10s} {r['N']:5d} {r['c']:6.3f} {f(r['precision'])} {f(r['recall'])} {f(r['f1'])} "
              f"{f(r['recall_at_1'])} {f(r.get('max_f1'))} {f(r['p_at_r80'])} {r['thr_at_r80']:5.2f} {r['ms']:7.2f}  {r['target']}",
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
