"""``intoer bench``: how fast and how big, on this machine (issue 13 item 1).

A benchmark, not a test: it asserts nothing and prints a table; ``--json`` writes every
number as one flat object so runs on two machines (or before/after a change) diff
cleanly. Short by default (route lengths 1k and 10k); ``--full`` adds 36k and 100k.
The measuring functions live in ``evaluation/bench.py``; this module picks the data,
runs them in order and formats the result.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from intoer_app.errors import ConfigError

LENGTHS = {"1k": 1_000, "10k": 10_000, "36k": 36_000, "100k": 100_000}
DEFAULT_LENGTHS = ("1k", "10k")
NORDLAND_SOURCE = "routes tiled and perturbed from real Nordland descriptors"
DEMO_SOURCE = "routes tiled and perturbed from synthetic demo-street descriptors (Nordland dataset absent)"
PER_LENGTH = ("route_frames", "match_ms_p50", "match_ms_p95", "match_pushes", "match_warmup",
              "match_warmup_s", "peak_rss_mb", "rss_after_load_mb", "route_load_s", "route_build_s")


def default_datasets() -> Path:
    """``$INTOER_DATASETS`` or ``../shared/datasets`` beside the repository (as the tests)."""
    env = os.environ.get("INTOER_DATASETS")
    return Path(env) if env else Path(__file__).resolve().parents[2].parent / "shared" / "datasets"


@dataclass
class BenchData:
    """What the bench runs on; ``load_data`` picks real folders when they exist."""

    embed_images: list  # BGR frames in memory, for the embed timings
    embed_source: str
    loop_route_dir: Path  # recorded with record_route, then navigated by loop_walk_dir
    loop_walk_dir: Path
    loop_source: str
    route_codes: np.ndarray  # uint8 (frames, dim): the tile of the long routes
    query_codes: np.ndarray  # uint8 (frames, dim): pushed against them
    route_source: str
    gp_query_codes: np.ndarray | None = None  # day_right codes: gp200 against the recorded day_left


def _codes(folder: Path, embedder) -> np.ndarray:
    """Usable frames' codes of a folder, through the descriptor cache ``intoer eval`` uses."""
    from intoer_app.embed.quality import frame_problem
    from intoer_app.evaluation.descriptors import folder_rows

    rows = folder_rows(folder, embedder.manifest_sha256,
                       lambda im: None if frame_problem(im) is not None else embedder.embed(im))
    return rows.rows[rows.valid]


def load_data(datasets: Path, embedder, work: Path, n_embed_images: int = 30) -> BenchData:
    """Gardens Point (embed frames, loop, gp200) and Nordland (long routes) when present,
    else the synthetic demo street for whatever is missing."""
    from intoer_app.capture.replay import list_images, read_image

    gp, nl = datasets / "gardens_point_walking", datasets / "nordland_seqslam_64x32"
    demo = None

    def demo_walk():
        nonlocal demo
        if demo is None:
            from intoer_app.demo.synthetic import generate_walk

            walk = generate_walk(seed=0)
            demo = (walk, *walk.write_folders(work / "demo"))
        return demo

    if (gp / "day_left").is_dir() and (gp / "day_right").is_dir():
        images = [read_image(f) for f in list_images(gp / "day_right")[:n_embed_images]]
        loop = (gp / "day_left", gp / "day_right",
                "Gardens Point day_right replayed on a recorded day_left route")
        gp_q = _codes(gp / "day_right", embedder)
        embed_src = f"Gardens Point day_right ({images[0].shape[1]}x{images[0].shape[0]})"
    else:
        walk, route_dir, query_dir = demo_walk()
        images = walk.query_frames[:n_embed_images]
        loop = (route_dir, query_dir, "synthetic demo street (Gardens Point dataset absent)")
        gp_q = None
        embed_src = f"synthetic demo street ({images[0].shape[1]}x{images[0].shape[0]})"
    if (nl / "summer").is_dir() and (nl / "winter").is_dir():
        route, query, src = _codes(nl / "summer", embedder), _codes(nl / "winter", embedder), NORDLAND_SOURCE
    else:
        walk = demo_walk()[0]
        route, query, src = embedder.embed_batch(walk.route_frames), embedder.embed_batch(walk.query_frames), DEMO_SOURCE
    return BenchData(images, embed_src, *loop, route, query, src, gp_q)


# Timed pushes per route length: 20 s of a walk at 10 frames/s, the same at every length.
# Until 2026-12-15 the long routes timed 20 (60 at 10k), a cap set when a push took 2.7 s
# at 100k: 2 s of a walk, too short a sample for its p50 (docs/performance.md).
PUSHES = 200


def _put_length(res: dict, label: str, m: dict) -> None:
    names = {"route_frames": "frames", "match_pushes": "pushes", "match_warmup": "warmup"}
    for key in PER_LENGTH:
        res[f"{key}_{label}"] = m.get(names.get(key, key))
    res[f"error_{label}"] = m.get("error")


def run_bench(data: BenchData, work: Path, *, lengths: dict[str, int], pushes: int | None = None,
              max_seconds: float = 300.0, seed: int = 0, jitter: int = 2, model_dir: Path | None = None,
              embed_repeats: int = 100, say=lambda msg: None) -> dict:
    """Every measurement, as one flat dict (labels of ``LENGTHS`` not run are null)."""
    from intoer_app.embed.embedder import Embedder
    from intoer_app.evaluation import bench as B
    from intoer_app.match import FlowParams
    from intoer_app.route.store import remove_route_file

    t_all = time.perf_counter()
    res: dict = {"created": datetime.now(timezone.utc).isoformat(timespec="seconds"), **B.system_info()}

    say("embed timings")
    e1 = Embedder(model_dir, threads=1)
    t1 = B.time_embed(e1, data.embed_images, embed_repeats)
    onnx = B.time_onnx(e1.bundle, data.embed_images[0], embed_repeats)
    t2 = B.time_embed(Embedder(model_dir, threads=2), data.embed_images, embed_repeats)
    gmacs, gsrc = B.onnx_gmacs(e1.bundle)
    res.update({
        "embed_ms_p50": t1["p50"], "embed_ms_p95": t1["p95"], "embed_ms_p50_threads2": t2["p50"],
        "embed_onnx_ms_p50": onnx["p50"], "embed_onnx_ms_p95": onnx["p95"], "embed_repeats": t1["n"],
        "embed_source": data.embed_source, "embed_model": e1.manifest.get("name"),
        "embed_gmacs": gmacs, "embed_gmacs_source": gsrc,
        "embed_gmacs_per_s": gmacs / (onnx["p50"] / 1000.0) if gmacs and onnx["p50"] else None,
        "embed_gmacs_per_s_basis": "embed_gmacs / embed_onnx_ms_p50 (the ONNX run alone, one thread)",
    })

    say(f"loop: {data.loop_source}")
    loop = B.loop_fps(data.loop_route_dir, data.loop_walk_dir, work, Embedder(model_dir))
    res.update({"loop_fps": loop["fps"], "loop_frames": loop["frames"], "loop_build_s": loop["build_s"],
                "loop_source": f"{data.loop_source}, replay at full speed, default threads "
                               "(build_pipeline + run_walk)", "loop_blas_threads": res["blas_threads_default"],
                "route_bytes_per_frame": loop["route_bytes_per_frame"],
                "route_bytes_source": f"{loop['route_frames']}-frame route recorded with record_route "
                                      "(code + thumbnail + row)"})

    window = int(getattr(FlowParams(), "window", 0) or 0)
    res.update({"route_source": data.route_source, "route_tile_frames": int(len(data.route_codes)),
                "route_jitter_levels": jitter, "route_seed": seed, "match_threads": 1,
                "match_timing": f"matcher.push after {window} warm-up pushes, timed apart as "
                                "match_warmup_s (the first frame steps every route column: the free "
                                "start), fresh subprocess per length, BLAS/OpenMP at 1 thread",
                "query_frames": int(len(data.query_codes)), "max_seconds": max_seconds})
    blas = []
    if data.gp_query_codes is not None:
        say("match gp200: Gardens Point day_right on the recorded day_left route")
        m = B.measure_route_subprocess(Path(loop["route_path"]), data.gp_query_codes,
                                       max(0, len(data.gp_query_codes) - window), window, max_seconds, model_dir)
        _put_length(res, "gp200", m)
        blas.append(m.get("blas_threads"))
    else:
        _put_length(res, "gp200", {"error": "Gardens Point dataset absent"})
    for label in LENGTHS:
        if label not in lengths:
            _put_length(res, label, {"error": "not run (--full adds it)"})
    for label, n in lengths.items():
        path = work / f"tiled_{label}.sqlite"
        say(f"match {label}: building a {n}-frame route")
        t0 = time.perf_counter()
        try:
            B.write_tiled_route(path, data.route_codes, n, e1, seed=seed, jitter=jitter)
        except MemoryError:
            _put_length(res, label, {"frames": n, "error": "MemoryError while building the route file"})
            continue
        build_s = time.perf_counter() - t0
        # the file just written (926 MB at 100k) goes to disk before the pushes are timed,
        # not beside them on the machine's two cores: a navigation loads a route recorded
        # before it
        os.sync()
        say(f"match {label}: pushes")
        m = B.measure_route_subprocess(path, data.query_codes, pushes or PUSHES, window,
                                       max_seconds, model_dir)
        m.setdefault("frames", n)
        m["route_build_s"] = build_s
        _put_length(res, label, m)
        blas.append(m.get("blas_threads"))
        remove_route_file(path)
    res["blas_threads"] = next((b for b in blas if b is not None), None)
    res["bench_seconds"] = time.perf_counter() - t_all
    return res


def _f(v, fmt: str, unit: str = "") -> str:
    return "n/a" if v is None else f"{v:{fmt}}{unit}"


def format_table(res: dict, labels: list[str]) -> str:
    """The short human-readable summary of a ``run_bench`` result."""
    lines = [f"intoer bench: {res['cpu_model']}, {res['cores']} cores; python {res['python_version']}, "
             f"numpy {res['numpy_version']}, onnxruntime {res['onnxruntime_version']}, "
             f"ortools {res['ortools_version']}, opencv {res['opencv_version']}",
             f"embed ({res['embed_source']}, {res['embed_model']}): p50 {_f(res['embed_ms_p50'], '.1f', ' ms')}, "
             f"p95 {_f(res['embed_ms_p95'], '.1f', ' ms')} (1 thread); p50 "
             f"{_f(res['embed_ms_p50_threads2'], '.1f', ' ms')} (2 threads); ONNX run alone "
             f"{_f(res['embed_onnx_ms_p50'], '.1f', ' ms')}",
             f"  {_f(res['embed_gmacs'], '.3f')} GMAC/frame ({res['embed_gmacs_source']}), "
             f"{_f(res['embed_gmacs_per_s'], '.1f')} GMAC/s",
             f"match: {res['route_source']}; queries: {res['query_frames']} frames; "
             f"{res['match_threads']} thread (BLAS {res['blas_threads']}), {res['match_step']} step",
             f"  {'route':<6} {'frames':>7} {'pushes':>6} {'p50 ms':>9} {'p95 ms':>9} {'peak RSS':>9} "
             f"{'load s':>7} {'start s':>7}  note"]
    for label in ["gp200", *labels]:
        g = lambda k: res.get(f"{k}_{label}")  # noqa: E731
        err = g("error") or ""
        lines.append(f"  {label:<6} {_f(g('route_frames'), 'd'):>7} {_f(g('match_pushes'), 'd'):>6} "
                     f"{_f(g('match_ms_p50'), '.1f'):>9} {_f(g('match_ms_p95'), '.1f'):>9} "
                     f"{_f(g('peak_rss_mb'), '.0f', ' MB'):>9} {_f(g('route_load_s'), '.2f'):>7} {_f(g('match_warmup_s'), '.2f'):>7}  {err}")
    lines += [f"route file: {_f(res['route_bytes_per_frame'] / 1024 if res['route_bytes_per_frame'] else None, '.1f')}"
              f" KB per frame ({res['route_bytes_source']})",
              f"loop: {_f(res['loop_fps'], '.1f')} frames/s over {res['loop_frames']} frames "
              f"({res['loop_source']}; start-up {_f(res['loop_build_s'], '.2f', ' s')})",
              f"({res['bench_seconds']:.0f} s)"]
    return "\n".join(lines)


def register(subparsers) -> None:
    """Add ``intoer bench`` to the CLI."""
    p = subparsers.add_parser(
        "bench", help="measure embedding, matching, memory, route load and loop speed",
        description="A benchmark (asserts nothing): embed time and GMAC/s of the shipped model, "
                    "push time, peak memory and load time of the online matcher on long routes "
                    f"({NORDLAND_SOURCE}), bytes per recorded frame, and end-to-end frames/s. "
                    "Short by default (routes of 1k and 10k frames); --full adds 36k and 100k.")
    p.add_argument("--json", type=Path, default=None, metavar="OUT", help="write every number as flat JSON")
    p.add_argument("--full", action="store_true", help="add the 36k and 100k routes (long, several GB)")
    p.add_argument("--pushes", type=int, default=None,
                   help=f"timed pushes per route length (default {PUSHES})")
    p.add_argument("--max-seconds", type=float, default=300.0,
                   help="time limit per route length; past it the length is reported as null (default 300)")
    p.add_argument("--datasets", type=Path, default=None,
                   help="public datasets folder (default: $INTOER_DATASETS or ../shared/datasets)")
    p.add_argument("--work-dir", type=Path, default=None, help="scratch folder for route files (default: a temp dir)")
    p.add_argument("--seed", type=int, default=0, help="seed of the code perturbation")
    p.add_argument("--model-dir", type=Path, default=None, help="model folder (default: the bundled models/)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from intoer_app.embed.embedder import Embedder

    if args.pushes is not None and args.pushes < 1:
        raise ConfigError(f"bench: --pushes must be >= 1, got {args.pushes}")
    if args.max_seconds <= 5:
        raise ConfigError(f"bench: --max-seconds must be > 5, got {args.max_seconds:g}")
    labels = list(LENGTHS) if args.full else list(DEFAULT_LENGTHS)
    say = lambda msg: print(f"bench: {msg}", file=sys.stderr, flush=True)  # noqa: E731
    work = Path(args.work_dir) if args.work_dir else Path(tempfile.mkdtemp(prefix="intoer-bench-"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        data = load_data(args.datasets or default_datasets(), Embedder(args.model_dir), work)
        res = run_bench(data, work, lengths={k: LENGTHS[k] for k in labels}, pushes=args.pushes,
                        max_seconds=args.max_seconds, seed=args.seed, model_dir=args.model_dir, say=say)
    finally:
        if args.work_dir is None:
            shutil.rmtree(work, ignore_errors=True)
    print(format_table(res, labels))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(res, indent=2) + "\n", encoding="utf-8")
    return 0
