"""Accuracy and speed of the matchers on the public datasets, with the shipped defaults.

    python benchmarks/match_accuracy.py [--kind online] [--pairs gp_dr_dl,...] [--c 0.95]

Every pair runs the product path (``intoer_app/evaluation/product_walk.py``, as
``intoer eval``): the route's db frames are recorded into a route file with
``record_route`` in one go (1 frame/s, contiguous times also where the first part of the
db is cut), and the query traverse is navigated through ``build_pipeline`` +
``run_walk`` at 1 frame/s. Frames the embedder refuses (dark Nordland frames) are skipped
as the device skips them: not in the route, answered -1 in the walk. Codes come from
the shipped embedder, cached per image (``CachedEmbedder``, ``$INTOER_CACHE_DIR``), so
only the first run embeds. ``N`` is the number of recorded route frames. Metrics:
``intoer_app.evaluation.metrics.evaluate`` (seed 002 Eq. 1-3) at the shipped operating
point, against the GT restricted to the recorded route frames (a query whose true
frames were all refused has no true match); ``P@R.8`` is the best precision on the
confidence-ranked PR curve at recall >= 0.80 and ``conf`` the confidence threshold that
gives it. ms/query is the matcher's own time per pushed frame (embedding and matcher
construction excluded).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import study_common as sc
from intoer_app.capture.replay import list_images
from intoer_app.embed.embedder import Embedder
from intoer_app.evaluation.descriptors import cache_dir
from intoer_app.evaluation.embed_cache import CachedEmbedder
from intoer_app.evaluation.metrics import load_gt, pr_curve
from intoer_app.evaluation.product_walk import FolderFrames, product_walk
from intoer_app.match import FlowParams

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


def route_frames(name: str) -> list[int]:
    """The db frames the pair's route is recorded from (in one go, times contiguous)."""
    db, _, _, keep, _ = PAIRS[name]
    n_db = len(list_images(DATA / db))
    return list(range(n_db)[slice(*keep) if isinstance(keep, tuple) else slice(0, keep)])


def run_pair(embedder, name: str, kind: str, params: FlowParams) -> dict:
    """One pair on the product path (``evaluation/product_walk.py``)."""
    db, q, gt_file, _, target = PAIRS[name]
    ans = product_walk(FolderFrames(DATA / db, route_frames(name)), FolderFrames(DATA / q), embedder,
                       matcher=kind, params=params, name=name)
    gt = load_gt(DATA / gt_file)
    m = ans.metrics(gt)
    curve = pr_curve(ans.pred, gt.restrict(ans.route_seq), ans.conf)
    ok = curve["recall"] >= 0.80
    m["p_at_r80"] = float(curve["precision"][ok].max()) if ok.any() else 0.0
    m["thr_at_r80"] = float(curve["threshold"][ok][np.argmax(curve["precision"][ok])]) if ok.any() else float("nan")
    return {"pair": name, "N": len(ans.route_seq), "c": ans.c, "ms": ans.ms_per_frame,
            "target": target, "answers": ans, **m}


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
    emb = CachedEmbedder(Embedder(), store=cache_dir())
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
