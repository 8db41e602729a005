"""Study (b): F1 and matching time vs the number of selected values (seed 002 Table 2).

    INTOER_CACHE_DIR=/tmp/evalcache .venv/bin/python benchmarks/study_compression.py

fp32 outputs of blocks 7+10 (37,632 values, ``study_features.py --full 7,10``); a random
selection of D values (prefix of one fixed permutation, so smaller selections are subsets
of larger ones) for D from the full size down to 1024; the online matcher with the shipped
defaults (c = auto). ``ms/query`` is the matcher's own time per pushed frame (standardize,
similarities to every route frame, window DP), on this machine's shared CPU.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import study_common as sc  # noqa: E402
from intoer_app.match.params import FlowParams  # noqa: E402

PAIRS = ("gp_right_vs_left", "gp_night_vs_day", "corridor", "nordland_300")
DIMS = (37632, 16384, 8192, 4096, 2048, 1024)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", default=",".join(PAIRS))
    ap.add_argument("--out", type=Path, default=Path("/tmp/intoer_study/compression.json"))
    ap.add_argument("--pool-cuts", default="11", help="further cuts (blocks joined by +) studied from the "
                    "8192-value pools, D <= 8192 (e.g. 11 or 11+12)")
    a = ap.parse_args(argv)
    pairs = [p for p in a.pairs.split(",") if p]
    sets = sorted({s for p in pairs for s in sc.PAIRS[p][:2]})
    sc.ensure_features(sets)
    feats = {s: sc.load_features(s) for s in sets}
    full = {s: f["full"] for s, f in feats.items()}
    valid = {s: sc.app_codes(s)[1] for s in sets}  # skip the frames the app skips
    perm = np.random.default_rng(sc_seed := 7).permutation(next(iter(full.values())).shape[1])
    params = FlowParams(solver="dp")
    res: dict = {}
    for d in DIMS:
        idx = np.sort(perm[:d])
        for p in pairs:
            db_name, q_name, _ = sc.PAIRS[p]
            db = full[db_name][:, idx].astype(np.float32)
            q = full[q_name][:, idx].astype(np.float32)
            res.setdefault(str(d), {})[p] = sc.run("online", db, q, sc.gt_for(p), params,
                                          valid=(valid[db_name], valid[q_name]))
        print(f"D={d}: " + " ".join(f"{p} F1 {sc.fmt(res[str(d)][p]['f1'], 2)} {res[str(d)][p]['ms_per_query']:.1f}ms"
                                    for p in pairs), file=sys.stderr, flush=True)
    pool_res: dict = {}
    for cut in [c for c in a.pool_cuts.split(",") if c]:
        blocks = tuple(int(v) for v in cut.split("+"))
        for d in (8192, 4096, 2048, 1024):
            for p in pairs:
                db_name, q_name, _ = sc.PAIRS[p]
                db, q = sc.select(feats[db_name], blocks, d), sc.select(feats[q_name], blocks, d)
                pool_res.setdefault(f"{cut} D={d}", {})[p] = sc.run(
                    "online", db, q, sc.gt_for(p), params, valid=(valid[db_name], valid[q_name]))
            print(f"cut {cut} D={d}: " + " ".join(f"{sc.fmt(pool_res[f'{cut} D={d}'][p]['f1'], 2)}" for p in pairs),
                  file=sys.stderr, flush=True)
    res.update({f"blocks {k}": v for k, v in pool_res.items()})
    sc.write_json(a.out, {"seed": sc_seed, "flow_params": params.__dict__, "rows": res})
    print("blocks 7+10 unless named; cells recall@1 / online F1\n")
    print("| D | " + " | ".join(pairs) + " | mean F1 | ms/query (mean) |\n|" + "---|" * (len(pairs) + 3))
    for d, r in res.items():
        f1 = [r[p]["f1"] or 0 for p in pairs]
        ms = np.mean([r[p]["ms_per_query"] for p in pairs])
        print(f"| {d} | " + " | ".join(f"{sc.fmt(r[p]['recall_at_1'], 2)} / {sc.fmt(r[p]['f1'], 2)}" for p in pairs)
              + f" | {np.mean(f1):.3f} | {ms:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
