"""The one evaluation path: record a route file, navigate a walk through it, collect answers.

A figure in the docs should be a figure of the product, so every evaluation that
scores the shipped matchers (``intoer eval``, ``benchmarks/match_accuracy.py``, the
studies, the guidance walks) runs what ``intoer record`` and ``intoer navigate`` run:

1. the route frames go through ``route.recorder.record_route`` into a SQLite route file
   in a temp folder (the same frame-skipping rule, codes, thumbnails, statistics);
2. ``nav.assemble.build_pipeline`` loads it and builds the matcher (any kind, with the
   given ``FlowParams``) and the cue policy (``PolicySettings``);
3. ``nav.walk.run_walk`` feeds the walk frames through the navigation core.

What comes back is per walk frame, in the route file's own numbering: the route index
(-1 = off route, rejected or skipped), the confidence, the nearest route frame, and the
``WalkLog`` (cues included). ``route_seq`` maps route indices back to the input frames.

Clocks (one rule): frames come with their own timestamps; frames read from an image
folder are ``1 / fps`` apart in the order given, with ``fps`` from the folder's
``fps.txt`` (one number) when it has one and ``FPS`` = 1 otherwise, on both clocks. The
public datasets' frames are about a second apart (Gardens Point), and 1 is what the
honest walks (``protocols.FPS``) and the shipped figures use. ``ImageFolderCamera``'s 10
is the nominal rate of a live camera spec (``intoer record --camera folder:DIR`` without
``--fps``), not a property of the images. A route cut from a traverse (``--drop-db``, a
detour) is recorded in one go: its times stay contiguous, with no hole where frames were
removed. A frame the embedder refuses (e.g. a dark Nordland frame) is skipped exactly as
``record_route`` and ``NavigationCore`` skip it: it is not in the route, and the walk
frame gets -1 with nothing pushed to the matcher.

Two kinds are not live matchers: ``offline`` answers with one graph over the whole walk
(``matcher.run`` on exactly what the core pushed, cues left out), and ``walk_rows``
evaluates descriptors a route file cannot hold (the studies' fp32 features, switched-off
standardization) with an in-memory route and the same core, clocks and skipping.
SeqSLAM is not a product matcher and keeps its own runner (``evaluation/runner.py``).
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable, Iterable, Iterator, Sequence

import numpy as np

from intoer_app.capture.frame import Frame
from intoer_app.capture.replay import list_images, read_image
from intoer_app.errors import ConfigError
from intoer_app.evaluation.metrics import GroundTruth, evaluate
from intoer_app.match.result import MatchResult
from intoer_app.nav.core import NavigationCore
from intoer_app.nav.walk import WalkLog, run_walk
from intoer_app.route.model import Route

FPS = 1.0  # frames per second of an image folder without fps.txt, on both clocks
FPS_FILE = "fps.txt"


def folder_fps(folder: Path) -> float:
    """The folder's frame rate: the number in its ``fps.txt``, else ``FPS``."""
    path = Path(folder) / FPS_FILE
    if not path.is_file():
        return FPS
    try:
        fps = float(path.read_text(encoding="utf-8").strip())
    except (OSError, ValueError):
        raise ConfigError(f"{path}: wants one number (frames per second)") from None
    if not fps > 0:
        raise ConfigError(f"{path}: frame rate must be positive, got {fps}")
    return fps


@dataclass(frozen=True)
class FolderFrames:
    """Frames of an image folder (sorted names): ``indices`` in that order (None = all),
    ``seq`` = the image's index in the folder, times ``k / fps`` (contiguous)."""

    folder: Path
    indices: Sequence[int] | None = None
    fps: float | None = None

    def __iter__(self) -> Iterator[Frame]:
        files = list_images(Path(self.folder))
        idx = range(len(files)) if self.indices is None else self.indices
        fps = self.fps if self.fps is not None else folder_fps(self.folder)
        for k, i in enumerate(idx):
            if not 0 <= int(i) < len(files):
                raise ConfigError(f"{self.folder}: no image {i} (the folder has {len(files)})")
            yield Frame(seq=int(i), timestamp=k / fps, image=read_image(files[int(i)]),
                        source=str(files[int(i)]))


@dataclass
class WalkAnswers:
    """Per walk frame (in walk order), answers in the route's own numbering."""

    pred: np.ndarray  # int64 route index, -1 = off route / rejected / skipped
    conf: np.ndarray  # float64 confidence, 0 for skipped frames
    best: np.ndarray  # int64 nearest route frame, -1 for skipped frames
    route_seq: np.ndarray  # int64 per route index: seq of the input frame it was recorded from
    route: Route  # the route as loaded from its file (times, landmarks, codes, statistics)
    log: WalkLog
    matcher: str  # the kind: online | offline | single
    ms_per_frame: float  # matcher time per pushed frame (embedding excluded)
    c: float  # the flow matchers' hidden cost as resolved on this route (nan for single)
    walk_desc: np.ndarray | None = None  # decoded rows the matcher saw (keep_descriptors)
    route_desc: np.ndarray | None = None  # decoded route rows (keep_descriptors)

    @property
    def skipped(self) -> np.ndarray:
        return np.array([s.match is None for s in self.log.steps], bool)

    def metrics(self, gt: GroundTruth) -> dict:
        """``evaluate`` against ``gt`` given in the input frames' seq numbering."""
        return evaluate(self.pred, gt.restrict(self.route_seq), self.conf, best_index=self.best)

    def pred_seq(self) -> np.ndarray:
        """Predictions as input route frame seqs (-1 stays -1)."""
        return np.where(self.pred >= 0, self.route_seq[np.clip(self.pred, 0, None)], -1)


class _Watch:
    """Wraps the core's matcher: times its pushes, keeps what it saw, and for the
    offline kind only collects the walk (answered at the end by ``run``)."""

    def __init__(self, inner, whole_walk: bool, keep: bool) -> None:
        self.inner, self.whole_walk, self.keep = inner, whole_walk, keep
        self.seen: list[np.ndarray] = []
        self.times: list[float] = []
        self.seconds = 0.0

    def push(self, desc: np.ndarray, timestamp: float = 0.0, motion=None) -> MatchResult:
        if self.whole_walk or self.keep:
            self.seen.append(np.asarray(desc, np.float32))
        self.times.append(float(timestamp))
        if self.whole_walk:
            return MatchResult(len(self.times) - 1, None, 0.0, timestamp=float(timestamp))
        t0 = time.perf_counter()
        res = self.inner.push(desc, timestamp, motion)
        self.seconds += time.perf_counter() - t0
        return res

    def finish(self, log: WalkLog) -> None:
        """Offline: one graph over every pushed frame replaces the placeholders."""
        if not self.whole_walk or not self.seen:
            return
        t0 = time.perf_counter()
        results = iter(self.inner.run(np.stack(self.seen)))
        self.seconds += time.perf_counter() - t0
        for s in log.steps:
            s.cues = []
            if s.match is not None:
                r = next(results)
                s.match = replace(r, timestamp=s.timestamp)
        log.cues = []

    def __getattr__(self, name):
        return getattr(self.inner, name)


def _answers(log: WalkLog, route: Route, route_seq, watch: _Watch, kind: str, route_desc) -> WalkAnswers:
    steps = log.steps
    pred = np.array(log.predicted_indices(), np.int64)
    conf = np.array([s.match.confidence if s.match else 0.0 for s in steps], np.float64)
    best = np.array([-1 if s.match is None or s.match.best_index is None else s.match.best_index
                     for s in steps], np.int64)
    n = max(len(watch.times), 1)
    walk_desc = np.stack(watch.seen) if watch.keep and watch.seen else None
    return WalkAnswers(pred, conf, best, np.asarray(route_seq, np.int64), route, log,
                       kind, 1000.0 * watch.seconds / n, float(getattr(watch.inner, "c", np.nan)),
                       walk_desc, route_desc if watch.keep else None)


def _run(pipe, walk: Iterable[Frame], route_seq, kind: str, keep: bool, say, buttons) -> WalkAnswers:
    watch = _Watch(pipe.core.matcher, kind == "offline", keep)
    pipe.core.matcher = watch
    log = run_walk(iter(walk), pipe.core, say=say, buttons=buttons)
    watch.finish(log)
    route_desc = pipe.embedder.decode(pipe.route.codes) if keep else None
    return _answers(log, pipe.route, route_seq, watch, kind, route_desc)


def product_walk(route: Iterable[Frame], walk: Iterable[Frame], embedder, *,
                 matcher: str = "online", params=None, policy=None, landmarks: Iterable = (),
                 buttons: dict[int, list[str]] | None = None, say: Callable | None = None,
                 name: str = "evaluation", camera: str | None = None,
                 on_pipeline: Callable | None = None, keep_descriptors: bool = False) -> WalkAnswers:
    """Record ``route`` into a route file, navigate ``walk`` through it (module doc).

    ``route``/``walk``: Frames with their timestamps, e.g. ``FolderFrames(dir, indices)``.
    ``embedder``: the real one, or ``CachedEmbedder`` around it. ``landmarks``, ``name``
    and ``camera`` go to ``record_route``, ``buttons`` and ``say`` to ``run_walk``, as
    they are. ``on_pipeline(pipe)`` is called before the walk starts, for callers that
    watch the cue policy while it runs (the guidance walks).
    """
    from intoer_app.nav.assemble import build_pipeline
    from intoer_app.route.recorder import record_route

    route_seq: list[int] = []
    if camera is None:
        camera = f"folder:{route.folder}" if isinstance(route, FolderFrames) else "frames"
    with tempfile.TemporaryDirectory(prefix="intoer_walk_") as td:
        path = Path(td) / "route.sqlite"
        record_route(iter(route), embedder, path, camera=camera, landmarks=landmarks, name=name,
                     on_frame=lambda f, idx: route_seq.append(f.seq))
        pipe = build_pipeline(path, matcher=matcher, params=params, policy=policy, embedder=embedder)
        if on_pipeline is not None:
            on_pipeline(pipe)
        return _run(pipe, walk, route_seq, matcher, keep_descriptors, say, buttons)


def walk_rows(route: np.ndarray, walk: np.ndarray, *, route_valid: np.ndarray | None = None,
              walk_valid: np.ndarray | None = None, matcher: str = "online", params=None,
              policy=None, stats: tuple[np.ndarray, np.ndarray] | None = None,
              fps: float = FPS) -> WalkAnswers:
    """The same core, clocks and skipping for float descriptors a route file cannot hold.

    Row ``i`` of ``route`` / ``walk`` stands for frame ``i`` of its traverse; a row whose ``valid`` is False is a
    frame the embedder refused (not in the route; skipped in the walk). The route is
    built in memory with contiguous times and ``route_statistics`` (or ``stats``), as
    ``record_route`` + ``finish_route`` would have stored it. Not a product figure: the
    descriptors are not the shipped model's codes.
    """
    from intoer_app.nav.assemble import assemble
    from intoer_app.route.store import route_statistics

    rv = np.ones(len(route), bool) if route_valid is None else np.asarray(route_valid, bool)
    wv = np.ones(len(walk), bool) if walk_valid is None else np.asarray(walk_valid, bool)
    seq = np.flatnonzero(rv)
    rows = np.ascontiguousarray(route[seq], np.float32)
    mean, std = stats if stats is not None else route_statistics(rows)
    loaded = Route(name="rows", manifest_sha256="", codes=rows,
                   timestamps=np.arange(len(seq), dtype=np.float64) / fps, mean=mean, std=std)
    pipe = assemble(loaded, _RowsEmbedder(rows.shape[1]), matcher=matcher, params=params, policy=policy)
    pipe.core = _RowsCore(pipe.route, pipe.embedder, pipe.core.matcher, pipe.core.policy)
    frames = (Frame(seq=q, timestamp=q / fps, image=_NO_IMAGE,
                    extra={"row": np.asarray(walk[q], np.float32) if wv[q] else None})
              for q in range(len(walk)))
    return _run(pipe, frames, seq, matcher, False, None, None)


_NO_IMAGE = np.zeros((1, 1, 3), np.uint8)


class _RowsEmbedder:
    """Stands in for the embedder when the descriptors are given: decode is identity."""

    manifest_sha256 = ""

    def __init__(self, dim: int) -> None:
        self.dim = dim

    def decode(self, rows: np.ndarray) -> np.ndarray:
        return np.asarray(rows, np.float32)


class _RowsCore(NavigationCore):
    """Takes each frame's descriptor from ``frame.extra['row']`` (None = refused)."""

    def embed(self, frame: Frame) -> np.ndarray | None:
        row = frame.extra.get("row")
        self.last_skip_reason = None if row is not None else f"frame {frame.seq}: refused"
        return row
