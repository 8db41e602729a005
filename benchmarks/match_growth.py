"""How matching time grows with the route: the exact step against the sparse one.

    python benchmarks/match_growth.py [--lengths 200,1000,3000,10000] [--pushes 40]

Routes are tiled and perturbed from real Nordland summer codes (as ``intoer bench``),
recorded at 10 frames/s, and walked by Nordland winter frames at 10 frames/s, in this
process with BLAS at one thread. For each length, ``FlowParams(candidates=...)`` "all"
(every column every frame: the exact mode) and "auto" (shipped) each get 30 untimed
pushes (the first frame steps every column in both) and ``--pushes`` timed ones. Prints
the table and draws ``docs/img/match_growth.png`` (log-log: the slope is the growth law)
with, for comparison, the sliding-window matcher's times as issue 13 measured them (W = 30
re-solved every frame, which W = 10 made about 3x faster; not re-measured here: that code
is gone).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from intoer_app.commands.bench import _codes  # noqa: E402
from intoer_app.embed.embedder import Embedder  # noqa: E402
from intoer_app.evaluation import bench as B  # noqa: E402
from intoer_app.evaluation.plots import loglog_png  # noqa: E402
from intoer_app.match import FlowParams  # noqa: E402

NL = Path(__file__).resolve().parents[2] / "shared" / "datasets" / "nordland_seqslam_64x32"
WARMUP = 30
# issue 13's table (2-core x86, before the streaming matcher, W = 30): frames -> push median ms
SLIDING_WINDOW_MS = {200: 11.0, 1000: 32.0, 10000: 330.0, 100000: 2750.0}


def p50_ms(route: Path, queries: np.ndarray, mode: str, pushes: int) -> float:
    """``intoer bench``'s own measurement (``evaluation.bench.measure_route``), in this
    process, with ``candidates=mode``."""
    m = B.measure_route(route, queries, pushes, WARMUP, budget_s=3600.0, params=FlowParams(candidates=mode))
    return float(m["match_ms_p50"])


def growth_setup(argv: list[str] | None, doc: str, lengths: str, pushes: int, png: str):
    """The growth benchmarks' shared start: flags, then the model and the real Nordland
    summer codes to tile routes from and winter codes to walk them with. None when the
    data is missing (said on stderr)."""
    ap = argparse.ArgumentParser(description=doc.split("\n")[1])
    ap.add_argument("--lengths", default=lengths)
    ap.add_argument("--pushes", type=int, default=pushes)
    ap.add_argument("--png", type=Path, default=Path(__file__).resolve().parents[1] / "docs" / "img" / png)
    a = ap.parse_args(argv)
    if not NL.is_dir():
        print(f"Nordland not found at {NL}; nothing to measure", file=sys.stderr)
        return None
    emb = Embedder(threads=1)
    return a, emb, _codes(NL / "summer", emb), _codes(NL / "winter", emb), [int(v) for v in a.lengths.split(",")]


def main(argv: list[str] | None = None) -> int:
    setup = growth_setup(argv, __doc__, "200,1000,3000,10000", 40, "match_growth.png")
    if setup is None:
        return 2
    a, emb, tile, queries, lengths = setup
    rows = {"all": [], "auto": []}
    print(f"{'frames':>8} {'exact ms':>9} {'sparse ms':>9}")
    with tempfile.TemporaryDirectory(prefix="intoer-growth-") as tmp:
        for n in lengths:
            route = B.write_tiled_route(Path(tmp) / f"r{n}.sqlite", tile, n, emb)
            for mode in rows:
                rows[mode].append(p50_ms(route, queries, mode, a.pushes))
            print(f"{n:8d} {rows['all'][-1]:9.1f} {rows['auto'][-1]:9.1f}", flush=True)
    x = np.asarray(lengths, float)
    for mode, name in (("all", "exact"), ("auto", "sparse (shipped)")):
        y = np.asarray(rows[mode])
        print(f"{name}: slope {np.polyfit(np.log10(x), np.log10(y), 1)[0]:.2f} (log ms per log frames)")
    old = sorted(SLIDING_WINDOW_MS.items())
    loglog_png(a.png, {"exact: every column": (x, np.asarray(rows["all"])),
                       "sparse (shipped)": (x, np.asarray(rows["auto"])),
                       "sliding window W=30 (issue 13)": (np.array([k for k, _ in old], float),
                                                          np.array([v for _, v in old]))},
               "route frames", "ms per frame (p50)", "match time vs route length")
    print(f"wrote {a.png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
