"""Study (a): which EfficientNet-Lite0 blocks make the best descriptor (seed 002 Sec. 4.3/4.5).

    INTOER_CACHE_DIR=/tmp/evalcache .venv/bin/python benchmarks/study_layers.py

fp32 block outputs (``study_features.py``, run automatically with the build Python when
missing), 8192 values drawn once at random from the cut (fixed permutation per block,
see ``study_common.select``), then the app's own online matcher with its shipped
defaults (``FlowParams()``, c = auto; ``solver='dp'``, the same optimum as OR-Tools for
f = 1, only faster). Reported per data pair: single-frame recall@1 (the matcher's
``best_index``: nearest route frame with the causal query statistics, no threshold) and
the online F1. Singles 0-15 first, then pairs of the best singles.
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import study_common as sc  # noqa: E402
from intoer_app.match.params import FlowParams  # noqa: E402

DEFAULT_PAIRS = ("gp_right_vs_left", "gp_night_vs_day", "corridor", "nordland_300")


def evaluate_cut(pair: str, blocks: tuple[int, ...], feats: dict, params: FlowParams, valid: dict,
                 dim: int = 8192) -> dict:
    db_name, q_name, _ = sc.PAIRS[pair]
    db = sc.select(feats[db_name], blocks, dim)
    q = sc.select(feats[q_name], blocks, dim)
    return sc.run("online", db, q, sc.gt_for(pair), params, valid=(valid[db_name], valid[q_name]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", default=",".join(DEFAULT_PAIRS))
    ap.add_argument("--singles", default="0-15", help="blocks to try alone, e.g. 0-15 or 4,7,10")
    ap.add_argument("--n-best", type=int, default=5, help="pairs are formed from the best N singles")
    ap.add_argument("--extra-pairs", default="7+10,4+7,4+10", help="pairs always tried")
    ap.add_argument("--out", type=Path, default=Path("/tmp/intoer_study/layers.json"))
    a = ap.parse_args(argv)
    pairs = [p for p in a.pairs.split(",") if p]
    if "-" in a.singles:
        lo, hi = (int(v) for v in a.singles.split("-"))
        singles = list(range(lo, hi + 1))
    else:
        singles = [int(v) for v in a.singles.split(",")]
    sets = sorted({s for p in pairs for s in sc.PAIRS[p][:2]})
    sc.ensure_features(sets)
    feats = {s: sc.load_features(s) for s in sets}
    valid = {s: sc.app_codes(s)[1] for s in sets}  # skip the frames the app skips (dark Nordland frames)
    params = FlowParams(solver="dp")
    rows: dict[str, dict[str, dict]] = {}

    def do(blocks: tuple[int, ...]) -> None:
        key = "+".join(map(str, blocks))
        if key in rows:
            return
        rows[key] = {}
        t0 = time.time()
        for p in pairs:
            rows[key][p] = evaluate_cut(p, blocks, feats, params, valid)
        print(f"blocks {key:6s} " + " ".join(f"{p}: R@1 {sc.fmt(rows[key][p]['recall_at_1'], 2)} "
                                              f"F1 {sc.fmt(rows[key][p]['f1'], 2)}" for p in pairs)
              + f"  ({time.time() - t0:.0f}s)", file=sys.stderr, flush=True)

    for b in singles:
        do((b,))
    mean_f1 = {k: sum(v[p]["f1"] or 0 for p in pairs) / len(pairs) for k, v in rows.items()}
    best = [int(k) for k, _ in sorted(mean_f1.items(), key=lambda kv: -kv[1])[: a.n_best]]
    combos = {tuple(sorted(c)) for c in itertools.combinations(best, 2)}
    combos |= {tuple(sorted(int(v) for v in e.split("+"))) for e in a.extra_pairs.split(",") if e}
    for c in sorted(combos):
        do(c)
    sc.write_json(a.out, {"params": params.__dict__, "pairs": pairs, "rows": rows})

    head = "| blocks | " + " | ".join(pairs) + " | mean F1 |"
    print("recall@1 / online F1 (FlowParams defaults, c=auto), 8192 random values, fp32\n")
    print(head)
    print("|" + "---|" * (len(pairs) + 2))
    for k, v in rows.items():
        mf = sum(v[p]["f1"] or 0 for p in pairs) / len(pairs)
        print(f"| {k} | " + " | ".join(f"{sc.fmt(v[p]['recall_at_1'], 2)} / {sc.fmt(v[p]['f1'], 2)}" for p in pairs)
              + f" | {mf:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
