"""``intoer eval``: localization accuracy of a matcher on a database/query pair with GT.

The descriptor path is the navigation path (see ``evaluation/runner.py``): the same
embedder, the same frame-skipping rule, the same decode, route statistics and matcher
factory. Descriptors are cached per folder and model (``evaluation/descriptors.py``).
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
        description="Embed a database and a query image folder with the shipped model, run a matcher "
                    "the way 'intoer navigate' does, and score it against a ground-truth CSV "
                    "(query_index,db_index_lo,db_index_hi; -1,-1 = no true match).")
    p.add_argument("--db", type=Path, required=True, metavar="DIR", help="database (route) image folder")
    p.add_argument("--query", type=Path, required=True, metavar="DIR", help="query (walk) image folder")
    p.add_argument("--gt", type=Path, required=True, metavar="CSV", help="ground truth CSV")
    p.add_argument("--matcher", choices=("online", "offline", "single", "seqslam"), default="online")
    p.add_argument("--drop-db", type=_drop, default=None, metavar="START:END",
                   help="remove db frames [START, END) (route change); GT is remapped")
    p.add_argument("--json", type=Path, default=None, metavar="OUT", help="write all metrics and parameters")
    p.add_argument("--plots", type=Path, default=None, metavar="DIR", help="write pr_curve.png and similarity.png")
    p.add_argument("--model-dir", type=Path, default=None, help="model folder (default: $INTOER_MODEL_DIR or models/)")
    p.add_argument("--cache-dir", type=Path, default=None,
                   help="descriptor cache (default: $INTOER_CACHE_DIR or ~/.cache/intoer/descriptors)")
    p.add_argument("--no-cache", action="store_true", help="always re-embed")
    g = p.add_argument_group("flow matcher parameters (default: the shipped FlowParams)")
    g.add_argument("--c", type=_c, default=None, help="hidden-node cost, or 'auto'")
    g.add_argument("--k-plus-1", type=int, default=None, help="children per node")
    g.add_argument("--window", type=int, default=None, help="online window W (query frames)")
    g.add_argument("--prior-frames", type=float, default=None, help="weight of the route stats prior")
    g.add_argument("--ratio", type=float, default=None, help="single-frame ratio-test threshold")
    g.add_argument("--min-confidence", type=float, default=None, help="reject matches below this confidence")
    g.add_argument("--f", type=int, default=None, help="units of flow")
    g.add_argument("--solver", choices=("ortools", "dp"), default=None)
    g.add_argument("--window-memory", type=float, default=None,
                   help="cap of what a slid window remembers (0 = the paper's free start)")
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
    from intoer_app.evaluation import runner
    from intoer_app.evaluation.descriptors import folder_rows
    from intoer_app.evaluation.metrics import load_gt

    gt = load_gt(gt_path)
    if matcher == "seqslam":
        from intoer_app.match.seqslam import SeqSLAMParams, preprocess

        params = params if params is not None else SeqSLAMParams()
        mid = f"seqslam:{params.width}x{params.height}:p{params.patch}"
        row_of = lambda im: preprocess(im, params)  # noqa: E731
        dbr = folder_rows(db, mid, row_of, "prep", cache, use_cache)
        qr = folder_rows(query, mid, row_of, "prep", cache, use_cache)
        n_db = dbr.rows.shape[0]
        _check_sizes(gt, gt_path, n_db, qr.rows.shape[0], db, query)
        run = runner.run_seqslam(dbr.rows, qr.rows, params, drop=drop)
        db_desc, q_desc = dbr.rows, qr.rows
        model_info = {"model": mid}
    else:
        from intoer_app.embed.embedder import Embedder
        from intoer_app.embed.quality import frame_problem
        from intoer_app.match.params import FlowParams

        params = params if params is not None else FlowParams()
        emb = Embedder(model_dir)
        row_of = lambda im: None if frame_problem(im) is not None else emb.embed(im)  # noqa: E731
        dbr = folder_rows(db, emb.manifest_sha256, row_of, "embed", cache, use_cache)
        qr = folder_rows(query, emb.manifest_sha256, row_of, "embed", cache, use_cache)
        n_db = dbr.rows.shape[0]
        _check_sizes(gt, gt_path, n_db, qr.rows.shape[0], db, query)
        db_desc, q_desc = emb.decode(dbr.rows), emb.decode(qr.rows)
        run = runner.run_descriptors(matcher, db_desc, q_desc, params, dbr.valid, qr.valid, drop)
        model_info = {"model": emb.manifest.get("name", ""), "model_manifest_sha256": emb.manifest_sha256}
    metrics = run.metrics(gt)
    out = {k: metrics[k] for k in METRIC_KEYS}
    out.update({k: v for k, v in metrics.items() if k not in out})
    out.update({
        "ms_per_query": run.ms_per_query, "matcher": run.matcher, "matcher_kind": matcher,
        "params": run.params, "db": str(db), "query": str(query), "gt": str(gt_path),
        "drop_db": list(drop) if drop else None, "n_db": n_db, "n_route": int(run.kept.size),
        "n_skipped_query": int((~qr.valid).sum()), "cached": bool(dbr.cached and qr.cached), **model_info,
    })
    if plots is not None:
        from intoer_app.evaluation import plots as P
        from intoer_app.evaluation.metrics import pr_curve

        sim = runner.similarity_matrix(db_desc, q_desc) if matcher != "seqslam" else -_sad(db_desc, q_desc)
        rgt = gt.restrict(run.kept)
        curve = pr_curve(run.pred, rgt, run.scores)
        label = f"{matcher} F1 {out['f1'] or 0:.2f} AUC {out['auc_pr'] or 0:.2f}"
        P.pr_curve_png(plots / "pr_curve.png", {label: (curve["recall"], curve["precision"])},
                       {label: (out["recall"] or 0.0, out["precision"] or 0.0)}, title=f"{Path(query).name} vs {Path(db).name}")
        P.similarity_png(plots / "similarity.png", sim, gt, run.pred_original(), drop)
        out["plots"] = [str(plots / "pr_curve.png"), str(plots / "similarity.png")]
    return out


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
