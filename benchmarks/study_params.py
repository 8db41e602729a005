"""Study (d): the flow's hidden cost c, children k+1 and online window W (seed 002 Fig. 17).

    INTOER_CACHE_DIR=/tmp/evalcache .venv/bin/python benchmarks/study_params.py

Descriptors: the shipped int8 model's codes on the product path (``sc.run_app``: a route
file, ``build_pipeline`` + ``run_walk``, as ``intoer eval`` and ``intoer navigate``). Matcher: the online flow matcher (``make_matcher('online')``)
with ``FlowParams`` defaults except the swept parameter (``solver='dp'``: the same optimum
as OR-Tools for f = 1). Three one-dimensional sweeps around the defaults plus the c x k+1
grid on Gardens Point right vs left; the "auto" row is the shipped rule without GT.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import study_common as sc  # noqa: E402
from intoer_app.match.params import FlowParams  # noqa: E402

PAIRS = ("gp_right_vs_left", "gp_night_vs_day", "gp_night_vs_left", "corridor", "nordland_300")
CS = ("auto", 0.7, 0.8, 0.85, 0.9, 0.95, 1.0)
KS = (2, 3, 4, 6)
WS = (5, 10, 20, 30)


def table(title: str, rows: dict, pairs, key: str = "f1") -> str:
    out = [f"\n{title}\n", "| value | " + " | ".join(pairs) + " | mean |", "|" + "---|" * (len(pairs) + 2)]
    for v, r in rows.items():
        vals = [r[p][key] for p in pairs]
        mean = sum(x or 0 for x in vals) / len(vals)
        cells = [f"{sc.fmt(r[p]['precision'], 2)} / {sc.fmt(r[p]['recall'], 2)} / **{sc.fmt(r[p]['f1'], 2)}**"
                 for p in pairs]
        out.append(f"| {v} | " + " | ".join(cells) + f" | {mean:.3f} |")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", default=",".join(PAIRS))
    ap.add_argument("--out", type=Path, default=Path("/tmp/intoer_study/params.json"))
    ap.add_argument("--skip-grid", action="store_true")
    ap.add_argument("--fp32-cut", default=None, metavar="BLOCKS",
                    help="use fp32 study features of this cut (e.g. 11, 8192 values) instead of the shipped model")
    a = ap.parse_args(argv)
    pairs = [p for p in a.pairs.split(",") if p]
    from intoer_app.embed.embedder import Embedder
    from intoer_app.match.offline import resolve_hidden_cost
    from intoer_app.match.similarity import standardize
    from intoer_app.route.store import route_statistics

    emb = Embedder()
    data = {p: sc.app_pair(p, emb) for p in pairs}
    if a.fp32_cut:
        blocks = tuple(int(v) for v in a.fp32_cut.split("+"))
        for p in pairs:
            db_name, q_name, _ = sc.PAIRS[p]
            sc.ensure_features([db_name, q_name])
            data[p] = replace(data[p], features=(sc.select(sc.load_features(db_name), blocks),
                                                 sc.select(sc.load_features(q_name), blocks)))
    base = FlowParams(solver="dp")
    auto_c = {}
    for p in pairs:
        rows = data[p].rows()
        db = rows[0][rows[2]]
        mean, std = route_statistics(db)
        auto_c[p] = resolve_hidden_cost(base, standardize(db, mean, std))
    res: dict = {"flow_params": base.__dict__, "auto_c": auto_c, "c": {}, "k_plus_1": {}, "window": {}, "grid": {}}
    for c in CS:
        res["c"][str(c)] = {p: sc.run_app("online", data[p], base.with_(c=c)) for p in pairs}
        print(f"c={c}: " + " ".join(f"{sc.fmt(res['c'][str(c)][p]['f1'], 2)}" for p in pairs), file=sys.stderr, flush=True)
    for k in KS:
        res["k_plus_1"][str(k)] = {p: sc.run_app("online", data[p], base.with_(k_plus_1=k, paces=tuple(v for v in base.paces if v <= k - 1))) for p in pairs}
        print(f"k+1={k}: " + " ".join(f"{sc.fmt(res['k_plus_1'][str(k)][p]['f1'], 2)}" for p in pairs), file=sys.stderr, flush=True)
    for w in WS:
        res["window"][str(w)] = {p: sc.run_app("online", data[p], base.with_(window=w)) for p in pairs}
        print(f"W={w}: " + " ".join(f"{sc.fmt(res['window'][str(w)][p]['f1'], 2)}" for p in pairs), file=sys.stderr, flush=True)
    if not a.skip_grid and "gp_right_vs_left" in data:
        for c in CS:
            for k in (2, 4, 6):
                r = sc.run_app("online", data["gp_right_vs_left"], base.with_(c=c, k_plus_1=k))
                res["grid"][f"{c}|{k}"] = r
    sc.write_json(a.out, res)
    print(f"matcher defaults: {base}\n")
    print("auto c per route: " + ", ".join(f"{p} {v:.3f}" for p, v in auto_c.items()))
    print(table(f"hidden cost c (k+1 = {base.k_plus_1}, W = {base.window}); cells precision / recall / **F1**", res["c"], pairs))
    print(table(f"children k+1 (c = auto, W = {base.window})", res["k_plus_1"], pairs))
    print(table(f"window W (c = auto, k+1 = {base.k_plus_1})", res["window"], pairs))
    if res["grid"]:
        print("\nGardens Point right vs left, F1 over c x k+1\n")
        print("| c \\ k+1 | 2 | 4 | 6 |\n|---|---|---|---|")
        for c in CS:
            print(f"| {c} | " + " | ".join(sc.fmt(res['grid'][f'{c}|{k}']['f1'], 3) for k in (2, 4, 6)) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
