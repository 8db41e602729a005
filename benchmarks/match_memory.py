"""How the matcher's memory grows with the route: peak and after-load RSS against N.

    python benchmarks/match_memory.py [--lengths 1000,3000,10000,36000,100000]

Routes are tiled and perturbed from real Nordland summer codes (as ``intoer bench``) and
walked by Nordland winter frames, each length in a fresh process
(``evaluation.bench.measure_route_subprocess``: the peak is that route's alone), with the
shipped matcher. Prints the table and draws ``docs/img/match_memory.png`` (log-log) with
the route's own 8-bit codes (N x 8192 bytes, the floor of any matcher that holds them)
and, for comparison, the sliding-window matcher's figures as issue 13 measured them
(float32 route, W = 30 re-solved every frame; not re-measured here: that code is gone).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

from intoer_app.evaluation import bench as B
from intoer_app.evaluation.plots import loglog_png
from match_growth import growth_setup
# issue 13's table (2-core x86, before the streaming matcher): frames -> peak RSS in MB
SLIDING_WINDOW_MB = {200: 130.0, 1000: 270.0, 10000: 1700.0, 36000: 3800.0, 100000: 4200.0}


def main(argv: list[str] | None = None) -> int:
    setup = growth_setup(argv, __doc__, "1000,3000,10000,36000,100000", 20, "match_memory.png")
    if setup is None:
        return 2
    a, emb, tile, queries, lengths = setup
    peak, loaded = [], []
    print(f"{'frames':>8} {'peak MB':>8} {'after load MB':>14} {'codes MB':>9}")
    with tempfile.TemporaryDirectory(prefix="intoer-memory-") as tmp:
        for n in lengths:
            route = B.write_tiled_route(Path(tmp) / f"r{n}.sqlite", tile, n, emb)
            m = B.measure_route_subprocess(route, queries, a.pushes, 30, max_seconds=1800.0)
            route.unlink()
            if m.get("error"):
                print(f"{n:8d} {m['error']}", file=sys.stderr)
                return 1
            peak.append(float(m["peak_rss_mb"]))
            loaded.append(float(m["rss_after_load_mb"]))
            print(f"{n:8d} {peak[-1]:8.0f} {loaded[-1]:14.0f} {n * emb.dim / 1e6:9.0f}", flush=True)
    x = np.asarray(lengths, float)
    old = sorted(SLIDING_WINDOW_MB.items())
    loglog_png(a.png, {"peak (shipped)": (x, np.asarray(peak)),
                       "after load (shipped)": (x, np.asarray(loaded)),
                       "route codes alone": (x, x * emb.dim / 1e6),
                       "sliding window (issue 13)": (np.array([k for k, _ in old], float),
                                                     np.array([v for _, v in old]))},
               "route frames", "MB", "matcher memory vs route length")
    print(f"wrote {a.png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
