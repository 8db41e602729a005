"""Headline table: ``intoer eval`` for every matcher on every shared data pair.

    INTOER_CACHE_DIR=/tmp/evalcache .venv/bin/python benchmarks/eval_datasets.py [--nordland]

Runs ``intoer_app.commands.eval.evaluate_folders`` (the function behind ``intoer eval``)
with the shipped defaults for online, offline, single-frame and SeqSLAM, on whole folders.
Nordland (1788 x 1788) is opt-in with ``--nordland`` and uses ``solver='dp'`` (the same
optimum as OR-Tools for f = 1; OR-Tools on the whole-walk graph is slow).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import study_common as sc  # noqa: E402
from intoer_app.commands.eval import evaluate_folders  # noqa: E402
from intoer_app.match.params import FlowParams  # noqa: E402

RUNS = {
    "gp right vs left": (sc.GP / "day_left", sc.GP / "day_right", sc.GP / "gt_aligned_pm2.csv", None),
    "gp night vs day_right": (sc.GP / "day_right", sc.GP / "night_right", sc.GP / "gt_aligned_pm2.csv", None),
    "gp night vs day_left": (sc.GP / "day_left", sc.GP / "night_right", sc.GP / "gt_aligned_pm2.csv", None),
    "gp off-route (db 0-99)": (sc.GP / "day_left", sc.GP / "day_right", sc.GP / "gt_aligned_pm2.csv", (100, 200)),
    "corridor": (sc.DATA / "corridor" / "ref", sc.DATA / "corridor" / "query", sc.DATA / "corridor" / "gt_query_ref.csv", None),
}
NORDLAND = {"nordland winter vs summer": (sc.NL / "summer", sc.NL / "winter", sc.NL / "gt_winter_summer.csv", None)}
MATCHERS = ("online", "offline", "single", "seqslam")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nordland", action="store_true")
    ap.add_argument("--matchers", default=",".join(MATCHERS))
    ap.add_argument("--out", type=Path, default=Path("/tmp/intoer_study/eval_datasets.json"))
    a = ap.parse_args(argv)
    runs = dict(RUNS, **(NORDLAND if a.nordland else {}))
    res: dict = {}
    for name, (db, q, gt, drop) in runs.items():
        for m in a.matchers.split(","):
            params = None
            if m != "seqslam" and name.startswith("nordland"):
                params = FlowParams(solver="dp")
            r = evaluate_folders(db, q, gt, m, params, drop)
            res.setdefault(name, {})[m] = r
            print(f"{name} {m}: P {sc.fmt(r['precision'], 2)} R {sc.fmt(r['recall'], 2)} F1 {sc.fmt(r['f1'], 2)}",
                  file=sys.stderr, flush=True)
    sc.write_json(a.out, res)
    print("cells precision / recall / **F1** (recall@1, AUC-PR, ms/query)\n")
    print("| data | " + " | ".join(a.matchers.split(",")) + " |\n|" + "---|" * (len(a.matchers.split(",")) + 1))
    for name, rr in res.items():
        print(f"| {name} | " + " | ".join(
            f"{sc.fmt(r['precision'], 2)} / {sc.fmt(r['recall'], 2)} / **{sc.fmt(r['f1'], 2)}** "
            f"({sc.fmt(r['recall_at_1'], 2)}, {sc.fmt(r['auc_pr'], 2)}, {r['ms_per_query']:.1f})" for r in rr.values()) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
