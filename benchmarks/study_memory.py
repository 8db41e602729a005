"""Study (g): a sliding window that remembers where the walk was (``window_memory``).

    nice .venv/bin/python benchmarks/study_memory.py            # about 15 minutes
    nice .venv/bin/python benchmarks/study_memory.py relocalization   # one part only

Three measurements, all with the shipped model and the online matcher:

1. every pair of ``benchmarks/match_accuracy.py`` with ``window_memory`` 0 (the paper's
   free start, the matcher before this study), 2, 3 (shipped) and 5;
2. walks at another pace than the recording (Gardens Point day_right / night_right on a
   day_left route, every 2nd frame = 2x, every frame twice = 0.5x), memory 0 vs 3 and
   the pace-switch cost;
3. relocalization: day_right walks 0..119, then jumps back to 40..199 (as if the camera
   had been carried elsewhere): frames until 10 answers in a row are right again.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from match_accuracy import DATA, GP, PAIRS, decoded, run_pair  # noqa: E402

from intoer_app.embed.embedder import Embedder  # noqa: E402
from intoer_app.evaluation.metrics import load_gt  # noqa: E402
from intoer_app.match import FlowParams  # noqa: E402
from intoer_app.match.online import OnlineFlowMatcher  # noqa: E402
from intoer_app.match.similarity import route_stats  # noqa: E402
from intoer_app.nav.policy import CuePolicy, RouteFacts  # noqa: E402


def accuracy(emb: Embedder) -> None:
    print("| window_memory | " + " | ".join(PAIRS) + " |")
    print("|---|" + "---|" * len(PAIRS))
    for wm in (0.0, 2.0, 3.0, 5.0):
        cells = []
        for name in PAIRS:
            r = run_pair(emb, name, "online", FlowParams(window_memory=wm))
            key = "p_at_r80" if r["target"].startswith("P") else "f1"
            cells.append(f"{r[key]:.3f}" + (" (P@R.8)" if key == "p_at_r80" else ""))
        print(f"| {wm:g} | " + " | ".join(cells) + " |", flush=True)


def score(route, mean, std, query, lo, hi, qs, params) -> tuple[float, float, float]:
    m = OnlineFlowMatcher(route, mean, std, params)
    tp = fp = 0
    for q in qs:
        r = m.push(query[q])
        if r.route_index is not None:
            ok = lo[q] <= r.route_index <= hi[q]
            tp, fp = tp + ok, fp + (not ok)
    p, rec = tp / max(tp + fp, 1), tp / len(qs)
    return p, rec, 2 * p * rec / max(p + rec, 1e-9)


def paces(emb: Embedder) -> None:
    route, _ = decoded(emb, f"{GP}/day_left")
    mean, std = route_stats(route)
    gt = load_gt(DATA / GP / "gt_aligned_pm2.csv")
    walks = {"2x": list(range(0, 200, 2)), "1x": list(range(200)), "0.5x": [i // 2 for i in range(400)]}
    settings = {"memory 0 (before)": FlowParams(window_memory=0.0),
                "memory 3, pace switch 0.75": FlowParams(pace_switch_cost=0.75),
                "memory 3, pace switch 1.5 (shipped)": FlowParams(),
                "still_cosine 1 (before study h)": FlowParams(still_cosine=1.0)}
    print("| query | walk | " + " | ".join(settings) + " |")
    print("|---|---|" + "---|" * len(settings))
    for q in ("day_right", "night_right"):
        query, _ = decoded(emb, f"{GP}/{q}")
        for label, qs in walks.items():
            cells = [score(route, mean, std, query, gt.lo, gt.hi, qs, p) for p in settings.values()]
            print(f"| {q} | {label} | " + " | ".join(f"F1 {c[2]:.3f}" for c in cells) + " |", flush=True)


def relocalization(emb: Embedder) -> None:
    route, _ = decoded(emb, f"{GP}/day_left")
    mean, std = route_stats(route)
    gt = load_gt(DATA / GP / "gt_aligned_pm2.csv")
    query, _ = decoded(emb, f"{GP}/day_right")
    qs = list(range(0, 120)) + list(range(40, 200))
    facts = RouteFacts("gp", len(route), (), tuple(float(i) for i in range(len(route))))
    print("| window_memory | frames to relocalize after the jump | confident wrong answers "
          "meanwhile | policy: \"off route\" / \"back on route\" (frames after the jump) | "
          "where-am-I positions after the jump (every 5th frame): right / wrong |")
    print("|---|---|---|---|---|")
    for wm in (0.0, 2.0, 3.0, 5.0):
        m = OnlineFlowMatcher(route, mean, std, FlowParams(window_memory=wm))
        policy = CuePolicy(facts)
        ok, said, state, answers = [], [], {}, [0, 0]
        for step, q in enumerate(qs):
            r = replace(m.push(query[q]), query_index=step, timestamp=float(step))
            ok.append(r.route_index is not None and gt.lo[q] <= r.route_index <= gt.hi[q])
            said.append(r.route_index is not None)
            for c in policy.update(r):
                if step >= 120 and c.kind.value in ("off_route", "back_on_route"):
                    state.setdefault(c.kind.value, step - 120)
            pos = policy.position_at(float(step)) if step >= 120 and step % 5 == 4 else None
            if pos is not None:
                answers[0 if gt.lo[q] <= pos <= gt.hi[q] else 1] += 1
        after, s_after = ok[120:], said[120:]
        first = next((i for i in range(len(after)) if all(after[i:i + 10])), None)
        wrong = sum(1 for i in range(first or len(after)) if s_after[i] and not after[i])
        print(f"| {wm:g} | {first} | {wrong} | {state.get('off_route')} / {state.get('back_on_route')} "
              f"| {answers[0]} / {answers[1]} |", flush=True)


def main() -> int:
    if not DATA.is_dir():
        print(f"datasets not found at {DATA}; nothing to measure", file=sys.stderr)
        return 2
    parts = sys.argv[1:] or ["accuracy", "pace", "relocalization"]
    emb = Embedder()
    for k, (name, fn) in enumerate((("accuracy", accuracy), ("pace", paces),
                                    ("relocalization", relocalization)), 1):
        if name in parts:
            print(f"\n## (g) {k}. {name}\n")
            fn(emb)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
