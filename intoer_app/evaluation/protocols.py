"""Honest walk protocols: route recordings and later walks built from real traverses.

A benchmark walk must give the product nothing a real walk would not. So every walk
here is two frame sequences with their own, contiguous clocks -- the route as a helper
would record it in one go (``intoer record``), the walk as the user's camera would see
it -- and nothing else: no time hole in the route where a part was cut out, no frame of
the walk aligned one to one with a route frame, no ground truth near the product.

How real use is imitated with traverses taken at one fixed spacing:

* **pace** (the user walks slower or faster than whoever recorded the route): the route
  keeps every ``a``-th frame of its traverse and the walk every ``b``-th of the other, so
  the walk moves ``b / a`` route frames per frame at the same frame rate -- 0.5x is a
  route of every 2nd frame walked frame by frame. Every frame is a real, distinct view;
  nothing is shown twice. A varying pace samples the walk at a smoothly varying step.
* **board rate** (the board processes fewer frames than the camera recorded the route
  at: a slow board, ``--max-fps``, frames dropped): the walker keeps the recording's
  pace, and the walk keeps every 2nd / 3rd frame, on its own clock 2 / 3 s apart. The
  same frames as the 2x walk, but here the timestamps say the walker is at the
  recording's pace: the motion model must read time, not frame counts.
* **stops**: the walker stands still for 5-20 frames, several times; the camera keeps
  seeing the same place with sensor noise (the frame repeated with seeded noise).
* **detour** from a route recorded in one go: a segment is cut out of the *route* and
  its frames keep consecutive times; the walk goes through the segment (off the route)
  and comes back.
* **shortcut**: a segment is cut out of the *walk* (its times consecutive): the walker
  skips that part of the route.
* **join mid-route**: the walk starts part-way along the route; **start before the
  route**: the route starts part-way along the walk's traverse.

Ground truth stays on the benchmark's side: each walk carries the true route range of
every walk frame in the route's own numbering (``GroundTruth``), from the dataset's CSV.
Pure: folders and CSVs in, plain specs out; ``evaluation/honest.py`` runs them.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from intoer_app.evaluation.metrics import GroundTruth, load_gt

FPS = 1.0  # frame rate of both clocks; Gardens Point frames are about 1 s apart
LANDMARK_EVERY = 40  # a synthetic landmark every this many route frames...
LANDMARK_FIRST = 20  # ...starting here


@dataclass(frozen=True)
class Traverse:
    """Two traverses of one place and the ground truth between them.

    ``span``: the original frames used from both (aligned), e.g. Nordland's part past
    the dark start. ``tune``: walks on this dataset may be used to choose parameters;
    the others are reported only (``docs/honest_walks.md``)."""

    name: str
    route_dir: Path
    walk_dir: Path
    gt_csv: Path
    span: tuple[int, int]
    tune: bool = False


@dataclass(frozen=True)
class WalkSpec:
    """One honest walk: which original frames make the route and the walk, in order.

    ``walk_noise[k]``: seed of the sensor noise added to walk frame k (a stop repeats a
    frame with new noise), -1 = the frame as recorded. ``gt``: per walk frame, the true
    route range in the route's numbering (-1 = truly off the route)."""

    name: str
    dataset: str
    protocol: str
    route_dir: Path
    walk_dir: Path
    route_frames: tuple[int, ...]
    walk_frames: tuple[int, ...]
    gt: GroundTruth = field(compare=False)
    walk_noise: tuple[int, ...] = ()
    tune: bool = False
    fps: float = FPS
    walk_fps: float | None = None  # the walk's own frame rate when not ``fps`` (board rate)

    @property
    def walk_rate(self) -> float:
        """Frames per second of the walk's clock."""
        return self.fps if self.walk_fps is None else self.walk_fps

    @property
    def route_times(self) -> np.ndarray:
        """The route's recording clock: one frame every 1 / fps seconds, no holes."""
        return np.arange(len(self.route_frames)) / self.fps

    @property
    def walk_times(self) -> np.ndarray:
        return np.arange(len(self.walk_frames)) / self.walk_rate

    def landmark_frames(self) -> list[int]:
        """Route indices of the synthetic landmarks ("door 1", ...)."""
        return list(range(LANDMARK_FIRST, len(self.route_frames) - 2, LANDMARK_EVERY))


def traverses(data: Path) -> list[Traverse]:
    """The four datasets of the protocols (see ``docs/honest_walks.md``)."""
    gp, cor, nl = data / "gardens_point_walking", data / "corridor", data / "nordland_seqslam_64x32"
    gpa = gp / "gt_aligned_pm2.csv"
    return [
        Traverse("gp_day", gp / "day_left", gp / "day_right", gpa, (0, 200), tune=True),
        Traverse("gp_night", gp / "day_left", gp / "night_right", gpa, (0, 200)),
        Traverse("corridor", cor / "ref", cor / "query", cor / "gt_query_ref.csv", (0, 111)),
        # 300 frames past the dark start (tunnels and night frames before 202)
        Traverse("nordland", nl / "summer", nl / "winter", nl / "gt_winter_summer.csv", (202, 502)),
    ]


def _spec(t: Traverse, protocol: str, route: np.ndarray, walk: np.ndarray,
          noise: np.ndarray | None = None, tag: str = "") -> WalkSpec:
    route = np.asarray(route, np.int64)
    walk = np.asarray(walk, np.int64)
    full = load_gt(t.gt_csv)
    gt = GroundTruth(full.lo[walk], full.hi[walk]).restrict(route)
    name = f"{t.name}_{protocol}{tag}"
    return WalkSpec(name, t.name, protocol, t.route_dir, t.walk_dir, tuple(route.tolist()),
                    tuple(walk.tolist()), gt,
                    tuple((noise if noise is not None else np.full(walk.size, -1)).tolist()),
                    t.tune)


def paced(t: Traverse, route_every: int, walk_step: np.ndarray | float, protocol: str) -> WalkSpec:
    """Route = every ``route_every``-th frame; walk = frames at cumulative ``walk_step``
    original frames per walk frame (a number, or one per step)."""
    a, b = t.span
    route = np.arange(a, b, route_every)
    n = b - a
    steps = np.broadcast_to(np.asarray(walk_step, np.float64), (4 * n,))
    pos = np.concatenate([[0.0], np.cumsum(steps)])
    walk = a + np.rint(pos[pos <= n - 1]).astype(np.int64)
    return _spec(t, protocol, route, np.unique(walk) if np.all(steps >= 1) else walk)


def varying_pace(t: Traverse, lo: float = 0.5, hi: float = 1.5, period: int = 40) -> WalkSpec:
    """Pace varying smoothly between ``lo`` and ``hi`` x the recording (route = every
    2nd frame, so the walk's step runs 2 lo .. 2 hi original frames)."""
    k = np.arange(4 * (t.span[1] - t.span[0]))
    pace = (lo + hi) / 2 + (hi - lo) / 2 * np.sin(2 * np.pi * k / period)
    return paced(t, 2, 2 * pace, "pace_var")


def board_rate(t: Traverse, every: int) -> WalkSpec:
    """The walker at the recording's pace; the board keeps every ``every``-th frame, so
    the walk's frames are ``every`` / fps seconds apart on its own clock."""
    a, b = t.span
    spec = _spec(t, f"rate_{1 / every:.2g}", np.arange(a, b), np.arange(a, b, every))
    return replace(spec, walk_fps=FPS / every)


def stops(t: Traverse, where=(0.2, 0.45, 0.7), lengths=(5, 12, 20)) -> WalkSpec:
    """Walk at the recording's pace, standing still ``lengths`` frames at ``where``
    (fractions of the walk); each repeated frame gets new sensor noise."""
    a, b = t.span
    walk, noise = [], []
    at = {a + int(f * (b - a)): n for f, n in zip(where, lengths)}
    for i in range(a, b):
        walk.append(i)
        noise.append(-1)
        for r in range(at.get(i, 0)):
            walk.append(i)
            noise.append(1000 * i + r)
    return _spec(t, "stops", np.arange(a, b), np.array(walk), np.array(noise))


def detour(t: Traverse, frac: tuple[float, float], tag: str) -> WalkSpec:
    """The route without a segment (recorded in one go: contiguous times); the walk
    goes through that segment."""
    a, b = t.span
    lo, hi = a + int(frac[0] * (b - a)), a + int(frac[1] * (b - a))
    i = np.arange(a, b)
    return _spec(t, "detour", i[(i < lo) | (i >= hi)], i, tag=tag)


def shortcut(t: Traverse, frac: tuple[float, float], tag: str) -> WalkSpec:
    """The whole route; the walk skips a segment of it."""
    a, b = t.span
    lo, hi = a + int(frac[0] * (b - a)), a + int(frac[1] * (b - a))
    i = np.arange(a, b)
    return _spec(t, "shortcut", i, i[(i < lo) | (i >= hi)], tag=tag)


def join_mid(t: Traverse, frac: float, tag: str) -> WalkSpec:
    """The walk starts ``frac`` of the way along the route."""
    a, b = t.span
    return _spec(t, "join_mid", np.arange(a, b), np.arange(a + int(frac * (b - a)), b), tag=tag)


def start_before(t: Traverse, frac: float, tag: str) -> WalkSpec:
    """The route starts ``frac`` of the way along the walk's traverse."""
    a, b = t.span
    return _spec(t, "start_before", np.arange(a + int(frac * (b - a)), b), np.arange(a, b), tag=tag)


PROTOCOLS = ("pace_1", "pace_0.5", "pace_0.67", "pace_1.5", "pace_2", "pace_var", "rate_0.5",
             "rate_0.33", "stops",
             "detour", "shortcut", "join_mid", "start_before")


def walks_for(t: Traverse) -> list[WalkSpec]:
    """Every protocol on one dataset, detours and the like at two positions."""
    return [
        paced(t, 1, 1.0, "pace_1"),
        paced(t, 2, 1.0, "pace_0.5"),
        paced(t, 3, 2.0, "pace_0.67"),
        paced(t, 2, 3.0, "pace_1.5"),
        paced(t, 1, 2.0, "pace_2"),
        varying_pace(t),
        board_rate(t, 2),
        board_rate(t, 3),
        stops(t),
        detour(t, (0.4, 0.6), "_a"),
        detour(t, (0.65, 0.8), "_b"),
        shortcut(t, (0.35, 0.5), "_a"),
        shortcut(t, (0.6, 0.75), "_b"),
        join_mid(t, 0.3, "_a"),
        join_mid(t, 0.6, "_b"),
        start_before(t, 0.33, "_a"),
        start_before(t, 0.6, "_b"),
    ]


def all_walks(data: Path) -> list[WalkSpec]:
    """Every protocol on every dataset found under ``data`` (missing ones are left out)."""
    out = []
    for t in traverses(data):
        if t.route_dir.is_dir() and t.walk_dir.is_dir() and t.gt_csv.is_file():
            out += walks_for(t)
    return out
