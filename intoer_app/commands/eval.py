"""``intoer eval``: localization accuracy of a matcher on a database/query pair with GT.

The online, offline and single matchers are measured on the product path
(``evaluation/product_walk.py``): the database folder is recorded into a route file with
``record_route`` (``--drop-db`` frames cut, the rest recorded in one go with contiguous
times), and the query folder is navigated through ``build_pipeline`` + ``run_walk``,
both at 1 frame/s unless a folder's ``fps.txt`` says otherwise. Codes are cached per
image and model (``evaluation/embed_cache.py``), so a second run does not re-run the
network. SeqSLAM, a baseline and not a product matcher, keeps its own runner.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import fields
from pathlib import Path

import numpy as np

from intoer_app.errors import ConfigError

METRIC_KEYS = ("precision", "recall", "f1", "recall_at_1", "recall_at_100p", "auc_pr", "max_f1",
               "mean_index_error", "precision_within_5", "n_queries", "n_matched")


def _drop(text: str) -> tuple[int, int]:
    try:
        a, b = (int(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--drop-db wants START:END (integers), got '{text}'") from None
    if not 0 <= a < b:
        raise argparse.ArgumentTypeError(f"--drop-db wants 0 <= START < END, got '{text}'")
    return (a, b)


def _c(text: str):
    if text == "auto":
        return "auto"
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--c wants a number or 'auto', got '{text}'") from None


def register(subparsers) -> None:
    """Add ``intoer eval`` to the CLI."""
    p = subparsers.add_parser(
        "eval", help="measure localization accuracy on a database/query pair with ground truth",
        description="Record the database image folder into a route file and navigate the query folder "
                    "through it, as 'intoer record' and 'intoer navigate' do (1 frame/s on both clocks "
                    "unless a folder holds fps.txt), and score the answers against a ground-truth CSV "
                    "(query_index,db_index_lo,db_index_hi; -1,-1 = no true match).")
    p.add_argument("--db", type=Path, required=True, metavar="DIR", help="database (route) image folder")
    p.add_argument("--query", type=Path, required=True, metavar="DIR", help="query (walk) image folder")
    p.add_argument("--gt", type=Path, required=True, metavar="CSV", help="ground truth CSV")
    p.add_argument("--matcher", choices=("online", "offline", "single", "seqslam"), default="online")
    p.add_argument("--drop-db", type=_drop, default=None, metavar="START:END",
                   help="remove db frames [START, END) (route change); GT is remapped")
    p.add_argument("--json", type=Path, default=None, metavar="OUT",
                   help="write all metrics, parameters and per-query answers")
    p.add_argument("--plots", type=Path, default=None, metavar="DIR", help="write pr_curve.png and similarity.png")
    p.add_argument("--model-dir", type=Path, default=None, help="model folder (default: $INTOER_MODEL_DIR or the shipped model)")
    p.add_argument("--cache-dir", type=Path, default=None,
                   help="descriptor cache (default: $INTOER_CACHE_DIR or ~/.cache/intoer/descriptors)")
    p.add_argument("--no-cache", action="store_true", help="always re-embed")
    g = p.add_argument_group("flow matcher parameters (default: the shipped FlowParams)")
    g.add_argument("--c", type=_c, default=None, help="hidden-node cost, or 'auto'")
    g.add_argument("--k-plus-1", type=int, default=None, help="children per node")
    g.add_argument("--window", type=int, default=None, help="frames the entry prior stays after the first fix")
    g.add_argument("--prior-frames", type=float, default=None, help="weight of the route stats prior")
    g.add_argument("--ratio", type=float, default=None, help="single-frame ratio-test threshold")
    g.add_argument("--min-confidence", type=float, default=None, help="reject matches below this confidence")
    g.add_argument("--f", type=int, default=None, help="units of flow")
    g.add_argument("--solver", choices=("ortools", "dp"), default=None)
    g.add_argument("--relocalize-cost", type=float, default=None,
                   help="cap on every path cost above the cheapest (the price of being found elsewhere)")
    s = p.add_argument_group("seqslam parameters (OpenSeqSLAM defaults)")
    s.add_argument("--ds", type=int, default=None, help="sequence length (default 10)")
    s.add_argument("--vmin", type=float, default=None, help="min velocity (default 0.8)")
    s.add_argument("--vmax", type=float, default=None, help="max velocity (default 1.2)")
    s.add_argument("--seq-ratio", type=float, default=None, help="accept when uniqueness ratio is below (default 1 = all)")
    p.set_defaults(func=run_eval)


def flow_params(args):
    """FlowParams with the flags that were given."""
    from intoer_app.match.params import FlowParams

    changes = {k: getattr(args, k) for k in ("c", "k_plus_1", "window", "prior_frames", "ratio",
                                             "min_confidence", "f", "solver", "relocalize_cost")
               if getattr(args, k, None) is not None}
    try:
        return FlowParams().with_(**changes)
    except TypeError as exc:
        raise ConfigError(f"match params: {exc}") from None


def seqslam_params(args):
    from intoer_app.match.seqslam import SeqSLAMParams

    names = {f.name for f in fields(SeqSLAMParams)}
    changes = {k: getattr(args, k) for k in ("ds", "vmin", "vmax") if getattr(args, k, None) is not None}
    if getattr(args, "seq_ratio", None) is not None:
        changes["ratio"] = args.seq_ratio
    assert set(changes) <= names
    return SeqSLAMParams(**changes)


def evaluate_folders(db: Path, query: Path, gt_path: Path, matcher: str = "online", params=None,
                     drop: tuple[int, int] | None = None, model_dir: Path | None = None,
                     cache: Path | None = None, use_cache: bool = True, plots: Path | None = None) -> dict:
    """Everything ``intoer eval`` reports, as a dict (the function behind the command)."""
    from intoer_app.capture.replay import list_images
    from intoer_app.evaluation.metrics import load_gt

    gt = load_gt(gt_path)
    n_db, n_q = len(list_images(Path(db))), len(list_images(Path(query)))
    _check_sizes(gt, gt_path, n_db, n_q, db, query)
    if matcher == "seqslam":
        run, extra = _seqslam(db, query, params, drop, cache, use_cache, plots is not None)
    else:
        run, extra = _product(db, query, matcher, params, drop, n_db, model_dir, cache, use_cache,
                              plots is not None)
    metrics = run.metrics(gt)
    out = {k: metrics[k] for k in METRIC_KEYS}
    out.update({k: v for k, v in metrics.items() if k not in out})
    out.update({
        "ms_per_query": run.ms_per_query, "matcher": run.matcher, "matcher_kind": matcher,
        "params": run.params, "db": str(db), "query": str(query), "gt": str(gt_path),
        "drop_db": list(drop) if drop else None, "n_db": n_db, "n_route": int(run.kept.size),
        "cached": extra.pop("cached"),
        **{k: v for k, v in extra.items() if k != "sim"},
    })
    # per query, in the db folder's numbering: what the walk said (-1 = off route / skipped)
    out["per_query"] = {"db_index": run.pred_original().tolist(), "confidence": run.scores.tolist(),
                        "best_db_index": np.where(run.best >= 0, run.kept[np.clip(run.best, 0, None)],
                                                  -1).tolist()}
    if plots is not None:
        _plots(plots, out, run, gt, extra["sim"], drop, matcher, db, query)
    return out


def _product(db: Path, query: Path, kind: str, params, drop, n_db: int, model_dir, cache,
             use_cache: bool, keep: bool):
    """online / offline / single: the product path (``evaluation/product_walk.py``): the db
    folder recorded into a route file in one go (dropped frames cut, times contiguous),
    the query folder navigated through it. Codes cached per image."""
    from intoer_app.embed.embedder import Embedder
    from intoer_app.evaluation.descriptors import cache_dir
    from intoer_app.evaluation.embed_cache import CachedEmbedder
    from intoer_app.evaluation.product_walk import FolderFrames, product_walk
    from intoer_app.evaluation.runner import RunResult, params_dict, similarity_matrix
    from intoer_app.match.params import FlowParams

    params = params if params is not None else FlowParams()
    emb = CachedEmbedder(Embedder(model_dir), store=(cache or cache_dir()) if use_cache else None)
    keep_db = [i for i in range(n_db) if drop is None or not drop[0] <= i < drop[1]]
    route, walk = FolderFrames(Path(db), keep_db), FolderFrames(Path(query))
    ans = product_walk(*_with_progress(route, walk, kind), emb, matcher=kind, params=params,
                       name=f"eval {Path(db).name}", camera=f"folder:{route.folder}",
                       keep_descriptors=keep)
    run = RunResult(ans.pred, ans.best, ans.conf, ans.route_seq, ans.ms_per_frame, kind, params_dict(params))
    sim = None
    if keep:  # queries x db in the original numbering; cut and refused frames stay 0
        sim = np.zeros((len(ans.pred), n_db), np.float32)
        if ans.walk_desc is not None:
            sim[np.ix_(~ans.skipped, ans.route_seq)] = similarity_matrix(ans.route_desc, ans.walk_desc)
    info = {"model": emb.manifest.get("name", ""), "model_manifest_sha256": emb.manifest_sha256}
    return run, {"cached": emb.computed == 0, "sim": sim, "n_skipped_query": int(ans.skipped.sum()), **info}


def _with_progress(route, walk, kind: str):
    """The two folders' frames as ``product_walk`` pulls them, each with a bar on stderr:
    recording the route (embedding) and navigating the walk (embedding + matching, the
    part that runs for minutes on Nordland). Only counts: the frames are the same."""
    from intoer_app.capture.replay import list_images
    from intoer_app.evaluation.progress import counted

    n_walk = len(list_images(walk.folder))
    after = f"match offline: one graph over the {n_walk} walk frames" if kind == "offline" else None
    return (counted(route, f"record {route.folder.name}", len(route.indices)),
            counted(walk, f"navigate {walk.folder.name} ({kind})", n_walk, after=after))


def _seqslam(db: Path, query: Path, params, drop, cache, use_cache: bool, keep: bool):
    """SeqSLAM is a baseline, not a product matcher: its own runner on cached vectors."""
    from intoer_app.evaluation import runner
    from intoer_app.evaluation.descriptors import folder_rows
    from intoer_app.match.seqslam import SeqSLAMParams, preprocess

    params = params if params is not None else SeqSLAMParams()
    mid = f"seqslam:{params.width}x{params.height}:p{params.patch}"
    row_of = lambda im: preprocess(im, params)  # noqa: E731
    dbr = folder_rows(db, mid, row_of, "prep", cache, use_cache)
    qr = folder_rows(query, mid, row_of, "prep", cache, use_cache)
    run = runner.run_seqslam(dbr.rows, qr.rows, params, drop=drop)
    sim = -_sad(dbr.rows, qr.rows) if keep else None
    return run, {"cached": bool(dbr.cached and qr.cached), "sim": sim, "model": mid,
                 "n_skipped_query": int((~qr.valid).sum())}


def _plots(plots: Path, out: dict, run, gt, sim, drop, matcher: str, db: Path, query: Path) -> None:
    from intoer_app.evaluation import plots as P
    from intoer_app.evaluation.metrics import pr_curve

    rgt = gt.restrict(run.kept)
    curve = pr_curve(run.pred, rgt, run.scores)
    label = f"{matcher} F1 {out['f1'] or 0:.2f} AUC {out['auc_pr'] or 0:.2f}"
    P.pr_curve_png(plots / "pr_curve.png", {label: (curve["recall"], curve["precision"])},
                   {label: (out["recall"] or 0.0, out["precision"] or 0.0)},
                   title=f"{Path(query).name} vs {Path(db).name}")
    P.similarity_png(plots / "similarity.png", sim, gt, run.pred_original(), drop)
    out["plots"] = [str(plots / "pr_curve.png"), str(plots / "similarity.png")]


def _check_sizes(gt, gt_path: Path, n_db: int, n_q: int, db: Path, query: Path) -> None:
    if n_q != len(gt):
        raise ConfigError(f"{gt_path}: {len(gt)} ground-truth rows but {n_q} images in {query}")
    if gt.hi.max(initial=-1) >= n_db:
        raise ConfigError(f"{gt_path}: ground truth points at db frame {int(gt.hi.max())} but {db} has {n_db} images")


def _sad(db: np.ndarray, q: np.ndarray) -> np.ndarray:
    return np.stack([np.abs(db - v[None]).mean(axis=1) for v in q])


def _fmt(v) -> str:
    if v is None:
        return "  n/a"
    return f"{v:6.3f}" if isinstance(v, float) else f"{v:6d}"


def summary(res: dict) -> str:
    lines = [f"intoer eval: {res['matcher']} on {Path(res['query']).name} vs {Path(res['db']).name}"
             f" ({res['n_queries']} queries, route {res['n_route']} of {res['n_db']} db frames"
             + (f", dropped {res['drop_db'][0]}:{res['drop_db'][1]}" if res["drop_db"] else "") + ")",
             f"  precision {_fmt(res['precision'])}   recall {_fmt(res['recall'])}   F1 {_fmt(res['f1'])}",
             f"  recall@1  {_fmt(res['recall_at_1'])}   R@100%P {_fmt(res['recall_at_100p'])}"
             f"   AUC-PR {_fmt(res['auc_pr'])}   max F1 {_fmt(res['max_f1'])}",
             f"  matched {res['n_matched']}/{res['n_queries']} (TP {res['tp']} FP {res['fp']} FN {res['fn']} TN {res['tn']})"
             f"   mean index error {_fmt(res['mean_index_error'])}   within 5 {_fmt(res['precision_within_5'])}",
             f"  {res['ms_per_query']:.2f} ms per query (matching only)"]
    p = res["params"]
    lines.append("  params: " + ", ".join(f"{k}={v}" for k, v in p.items()))
    return "\n".join(lines)


def run_eval(args) -> int:
    params = seqslam_params(args) if args.matcher == "seqslam" else flow_params(args)
    res = evaluate_folders(args.db, args.query, args.gt, args.matcher, params, args.drop_db,
                           args.model_dir, args.cache_dir, not args.no_cache, args.plots)
    print(summary(res))
    if args.json is not None:
        try:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps(res, indent=1, default=_json_default) + "\n")
        except OSError as exc:
            raise ConfigError(f"{args.json}: cannot write JSON ({exc.strerror})") from None
        print(f"  wrote {args.json}", file=sys.stderr)
    return 0


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, (Path,)):
        return str(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o).__name__)
