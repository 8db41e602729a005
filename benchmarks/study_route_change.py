"""Study (e): route changes (seed 002 Fig. 18) - precision with and without hidden nodes.

    INTOER_CACHE_DIR=/tmp/evalcache .venv/bin/python benchmarks/study_route_change.py

Shipped int8 descriptors on the product path (as ``intoer eval``: the route recorded
into a route file in one go, so a removed part leaves no time hole). Protocols, each by
removing database frames (``--drop-db``; GT remapped, queries of the removed part have
no true match):
``full`` (nothing removed), ``first_third`` (seed 002 Fig. 18: the first third of the
database removed), ``detour`` (a middle 20 % removed: the walk leaves the route and comes
back), and on Gardens Point ``db_first100`` (the dataset's off-route file: the database
ends at frame 99). "No hidden" = hidden cost 3.0, above any distance (d = 1 - cos <= 2),
so the graph can never say "off route"; the single-frame matcher without ratio test
(ratio 1.01) is its counterpart.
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

PAIRS = ("gp_right_vs_left", "gp_night_vs_day", "corridor", "nordland_300")
BASE = FlowParams(solver="dp")
MATCHERS = {
    "online (c auto)": ("online", BASE),
    "online (c 0.9)": ("online", BASE.with_(c=0.9)),
    "online (c 0.95)": ("online", BASE.with_(c=0.95)),
    "online, no hidden": ("online", BASE.with_(c=3.0)),
    "offline (c auto)": ("offline", BASE),
    "offline, no hidden": ("offline", BASE.with_(c=3.0)),
    "single, ratio 0.9": ("single", BASE),
    "single, no ratio": ("single", BASE.with_(ratio=1.01)),
}


def protocols(pair: str, n_db: int) -> dict:
    out = {"full": None, "first_third": (0, n_db // 3), "detour": (int(0.4 * n_db), int(0.6 * n_db))}
    if pair.startswith("gp_"):
        out["db_first100"] = (100, n_db)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", default=",".join(PAIRS))
    ap.add_argument("--out", type=Path, default=Path("/tmp/intoer_study/route_change.json"))
    ap.add_argument("--fp32-cut", default=None, metavar="BLOCKS",
                    help="use fp32 study features of this cut (e.g. 11 or 11+15, 8192 values) "
                         "instead of the shipped int8 model")
    a = ap.parse_args(argv)
    from intoer_app.embed.embedder import Embedder

    emb = Embedder()
    res: dict = {}
    for pair in [p for p in a.pairs.split(",") if p]:
        data = sc.app_pair(pair, emb)
        if a.fp32_cut:
            blocks = tuple(int(v) for v in a.fp32_cut.split("+"))
            db_name, q_name, _ = sc.PAIRS[pair]
            sc.ensure_features([db_name, q_name])
            data = replace(data, features=(sc.select(sc.load_features(db_name), blocks),
                                           sc.select(sc.load_features(q_name), blocks)))
        for proto, drop in protocols(pair, data.n_db).items():
            for name, (kind, params) in MATCHERS.items():
                m = sc.run_app(kind, data, params, drop)
                res.setdefault(pair, {}).setdefault(proto, {})[name] = m
            print(f"{pair} {proto}: " + " ".join(f"{n.split(',')[0][:7]} P{sc.fmt(r['precision'], 2)}"
                                                  for n, r in res[pair][proto].items()), file=sys.stderr, flush=True)
    sc.write_json(a.out, {"flow_params": BASE.__dict__, **res})
    print(f"matcher defaults: {BASE}")
    for pair, protos in res.items():
        print(f"\n**{pair}** - cells precision / recall / F1 (drop: {', '.join(f'{k} {v}' for k, v in protocols(pair, 10**6).items() if v)})\n")
        print("| matcher | " + " | ".join(protos) + " |\n|" + "---|" * (len(protos) + 1))
        for name in MATCHERS:
            print(f"| {name} | " + " | ".join(f"{sc.fmt(r[name]['precision'], 2)} / {sc.fmt(r[name]['recall'], 2)} / "
                                               f"{sc.fmt(r[name]['f1'], 2)}" for r in protos.values()) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
