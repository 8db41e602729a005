"""How hard is the demo walk? ``python -m intoer_app.demo.check --seeds 0,1,2``

Prints, per seed: generation time, single-frame recall@1 (standardized cosine with the
shipped embedder, each traverse standardized by its own per-dimension mean/std), how the
best similarity of detour frames compares with on-route frames, and precision/recall of
the matchers against the walk's ground truth. The numbers are measured, not asserted:
this is the benchmark behind the demo's quality claims.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from intoer_app.demo.synthetic import SyntheticWalk, generate_walk


def standardized_similarity(route: np.ndarray, query: np.ndarray) -> np.ndarray:
    """Cosine similarity after standardizing each traverse by its own statistics."""

    def z(x: np.ndarray) -> np.ndarray:
        x = (x - x.mean(0)) / (x.std(0) + 1e-6)
        return x / (np.linalg.norm(x, axis=1, keepdims=True) + 1e-12)

    return z(query) @ z(route).T


def single_frame_report(sim: np.ndarray, gt: list[tuple[int, int]]) -> dict:
    g = np.asarray(gt)
    on = g[:, 0] >= 0
    best = sim.argmax(1)
    best_sim = sim.max(1)
    hit = (g[on, 0] <= best[on]) & (best[on] <= g[on, 1])
    return {
        "recall_at_1": float(hit.mean()),
        "on_route_best_sim_median": float(np.median(best_sim[on])),
        "on_route_best_sim_p10": float(np.percentile(best_sim[on], 10)),
        "detour_best_sim_median": float(np.median(best_sim[~on])) if (~on).any() else None,
        "detour_best_sim_max": float(best_sim[~on].max()) if (~on).any() else None,
    }


def matcher_report(route: np.ndarray, query: np.ndarray, walk: SyntheticWalk, kinds: list[str]) -> dict:
    from intoer_app.evaluation.metrics import GroundTruth, evaluate
    from intoer_app.match import make_matcher
    from intoer_app.match.similarity import route_stats

    g = np.asarray(walk.gt, np.int64)
    truth = GroundTruth(g[:, 0].copy(), g[:, 1].copy())
    mean, std = route_stats(route)
    out = {}
    for kind in kinds:
        results = make_matcher(kind, route, mean, std).run(query)
        pred = np.array([-1 if r.route_index is None else r.route_index for r in results])
        ev = evaluate(pred, truth)
        off = g[:, 0] < 0
        out[kind] = {"precision": ev["precision"], "recall": ev["recall"],
                     "detour_frames_matched": int((pred[off] >= 0).sum()), "detour_frames": int(off.sum())}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0", help="comma-separated seeds (default 0)")
    ap.add_argument("--n-route", type=int, default=120)
    ap.add_argument("--matchers", default="online,offline", help="matcher kinds, '' for none")
    args = ap.parse_args(argv)
    from intoer_app.embed.embedder import Embedder

    embedder = Embedder()
    for seed in (int(s) for s in args.seeds.split(",")):
        t0 = time.perf_counter()
        c0 = time.process_time()
        walk = generate_walk(seed, args.n_route)
        report: dict = {"seed": seed, "n_route": len(walk.route_frames), "n_query": len(walk.query_frames),
                        "detour": list(walk.detour), "generate_wall_s": round(time.perf_counter() - t0, 2),
                        "generate_cpu_s": round(time.process_time() - c0, 2)}
        route = embedder.decode(embedder.embed_batch(walk.route_frames))
        query = embedder.decode(embedder.embed_batch(walk.query_frames))
        report.update(single_frame_report(standardized_similarity(route, query), walk.gt))
        kinds = [k for k in args.matchers.split(",") if k]
        if kinds:
            report["matchers"] = matcher_report(route, query, walk, kinds)
        print(json.dumps(report, default=lambda v: round(v, 4) if isinstance(v, float) else v), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
