"""Soak: the real-time loop on a live-like camera for a long time, logging as it runs.

    .venv/bin/python scripts/soak.py --route R.sqlite --folder DIR [--frames 20000]
        [--fps 10] [--every 30] [--json OUT]

The camera loops the image folder forever as a *live* source (frames stamped on the
monotonic clock at ``--fps``, stale frames dropped as on the device), so the whole
pipeline (shipped model, route file, matcher, cue policy) runs as it would for hours on
the wearable. Every ``--every`` seconds one line reports frames captured, localized and
dropped so far, and resident memory, so a slow leak or a falling frame rate shows while
it runs, not only at exit. At the end: a JSON summary with RSS growth per 1000 frames.
A short variant runs in CI (``tests/test_soak.py``).
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from pathlib import Path

from intoer_app.capture.frame import Frame
from intoer_app.capture.replay import list_images, read_image
from intoer_app.evaluation.bench import rss_mb
from intoer_app.nav.assemble import build_pipeline
from intoer_app.nav.realtime import RealtimeLoop


class LoopingLiveCamera:
    """Images of a folder, round and round, as a live camera at ``fps``."""

    live = True

    def __init__(self, folder: Path, fps: float, frames: int) -> None:
        self.name = f"soak:{folder}"
        self.period, self.limit = 1.0 / fps, frames
        self._images = [read_image(p) for p in list_images(folder)]
        if not self._images:
            raise SystemExit(f"{folder}: no images")
        self._n, self._next = 0, 0.0
        self._stop = threading.Event()

    def open(self) -> None:
        self._next = time.monotonic()

    def read(self) -> Frame | None:
        if self._n >= self.limit or self._stop.is_set():
            return None
        wait = self._next - time.monotonic()
        if wait > 0 and self._stop.wait(wait):
            return None
        self._next += self.period
        frame = Frame(seq=self._n, timestamp=time.monotonic(),
                      image=self._images[self._n % len(self._images)], source=self.name)
        self._n += 1
        return frame

    def stop(self) -> None:
        self._stop.set()

    def close(self) -> None:
        pass


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--route", type=Path, required=True)
    ap.add_argument("--folder", type=Path, required=True)
    ap.add_argument("--frames", type=int, default=20000)
    ap.add_argument("--fps", type=float, default=10.0)
    ap.add_argument("--every", type=float, default=30.0, help="seconds between log lines")
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args(argv)
    pipe = build_pipeline(a.route)
    loop = RealtimeLoop(LoopingLiveCamera(a.folder, a.fps, a.frames), pipe.core,
                        stats_every_s=1e9)  # this script logs, with memory
    rss0 = rss_mb()[0]
    t0 = time.monotonic()
    done = threading.Event()

    def report() -> None:
        while not done.wait(a.every):
            s = loop.stats
            print(f"soak {time.monotonic() - t0:7.0f} s: {s.captured} captured, "
                  f"{s.localized} localized, {loop.dropped} dropped stale, "
                  f"rss {rss_mb()[0]:.1f} MB", flush=True)

    th = threading.Thread(target=report, daemon=True)
    th.start()
    try:
        stats = loop.run()
    finally:
        done.set()
        th.join()  # its last line out whole before the summary (two threads' prints interleaved)
    rss1 = rss_mb()[0]
    out = {"frames": stats.captured, "localized": stats.localized, "dropped": stats.dropped,
           "wall_s": round(stats.wall_s, 1), "rss_start_mb": rss0, "rss_end_mb": rss1,
           "rss_growth_mb_per_1000_frames":
               round((rss1 - rss0) / max(stats.captured, 1) * 1000, 3)
               if rss0 is not None and rss1 is not None else None}
    print(json.dumps(out), flush=True)
    if a.json:
        a.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
