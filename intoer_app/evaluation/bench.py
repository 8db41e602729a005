"""Measuring functions behind ``intoer bench`` (issue 13): embed, match, memory, load, loop.

Why these shapes:

- Match time, peak memory and route load are measured per route length in a **fresh
  subprocess** (``python -m intoer_app.evaluation.bench``), so the peak RSS is that
  length's own and the BLAS thread count is pinned to 1 before numpy is imported.
- Long routes are written straight into a route file with ``RouteWriter`` from real
  descriptor codes, tiled and perturbed by a few code levels, so a 100k-frame route
  takes seconds to build and matching sees real descriptor statistics.
- Only public entry points are used (``build_pipeline``, ``record_route``, ``run_walk``,
  ``Embedder``), so the numbers stay comparable while the matcher is rewritten.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Iterator, Sequence

import numpy as np

from intoer_app.match import kernel

FPS = 10.0  # the live camera's default frame rate: route and query timestamps
THREAD_ENV = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
              "NUMEXPR_NUM_THREADS", "VECLIB_MAXIMUM_THREADS")
_BLAS_THREAD_FUNCS = ("scipy_openblas_get_num_threads64_", "openblas_get_num_threads64_",
                      "openblas_get_num_threads", "MKL_Get_Max_Threads")


def percentiles(ms: Sequence[float]) -> tuple[float | None, float | None]:
    """(median, 95th percentile) of a list of timings; (None, None) when empty."""
    if len(ms) == 0:
        return None, None
    a = np.asarray(ms, np.float64)
    return float(np.percentile(a, 50)), float(np.percentile(a, 95))


# ---------------------------------------------------------------- machine and libraries

def blas_threads() -> int | None:
    """Threads the loaded OpenBLAS/MKL would use, asked from the library itself (the env
    var alone does not say what a library defaults to); None when no BLAS is found."""
    import ctypes

    try:
        maps = Path("/proc/self/maps").read_text()
    except OSError:
        maps = ""
    for lib in sorted(set(re.findall(r"(/\S*(?:openblas|mkl_rt)\S*\.so\S*)", maps))):
        try:
            handle = ctypes.CDLL(lib)
        except OSError:
            continue
        for name in _BLAS_THREAD_FUNCS:
            fn = getattr(handle, name, None)
            if fn is not None:
                fn.restype = ctypes.c_int
                return int(fn())
    env = os.environ.get("OPENBLAS_NUM_THREADS") or os.environ.get("OMP_NUM_THREADS")
    return int(env) if env and env.isdigit() else None


def _version(module: str) -> str | None:
    try:
        mod = __import__(module)
    except ImportError:
        return None
    return str(getattr(mod, "__version__", None))


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith(("model name", "hardware", "cpu model")):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def system_info() -> dict:
    """CPU, cores, BLAS threads of this process, and the library versions measured."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return {
        "cpu_model": cpu_model(), "cores": cores, "machine": platform.machine(),
        "blas_threads_default": blas_threads(),
        "python_version": platform.python_version(), "numpy_version": np.__version__,
        "onnxruntime_version": _version("onnxruntime"), "ortools_version": _version("ortools"),
        "opencv_version": _version("cv2"),
        # the matcher's inner loops: compiled at install (match/kernel.py) or numpy's
        "match_step": "compiled" if kernel.available() else "numpy",
    }


def rss_mb() -> tuple[float | None, float | None]:
    """(current, peak) resident memory of this process in MB (VmRSS, VmHWM)."""
    vals: dict[str, float] = {}
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            key, _, rest = line.partition(":")
            if key in ("VmRSS", "VmHWM"):
                vals[key] = int(rest.split()[0]) / 1024.0  # kB
    except OSError:
        pass
    if "VmHWM" not in vals:
        import resource

        vals["VmHWM"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: kB
    return vals.get("VmRSS"), vals.get("VmHWM")


# ---------------------------------------------------------------- embedding

def time_embed(embedder, images: Sequence[np.ndarray], repeats: int = 60, warmup: int = 5) -> dict:
    """Median/p95 ms of the whole ``embedder.embed(image)`` (preprocess + ONNX + code),
    cycling through ``images`` already in memory (decoding files is not embedding)."""
    if not images:
        return {"p50": None, "p95": None, "n": 0}
    for i in range(warmup):
        embedder.embed(images[i % len(images)])
    ms = []
    for i in range(repeats):
        t0 = time.perf_counter()
        embedder.embed(images[i % len(images)])
        ms.append(1000.0 * (time.perf_counter() - t0))
    p50, p95 = percentiles(ms)
    return {"p50": p50, "p95": p95, "n": repeats}


def _session(onnx_path: Path, threads: int = 1, profile_dir: Path | None = None):
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads, opts.inter_op_num_threads = threads, 1
    opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    if profile_dir is not None:  # the QDQ graph as written: Conv nodes keep their weight shapes
        opts.enable_profiling = True
        opts.profile_file_prefix = str(profile_dir / "ort")
        opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_DISABLE_ALL
    return ort.InferenceSession(str(onnx_path), opts, providers=["CPUExecutionProvider"])


def _network_input(bundle, image: np.ndarray) -> np.ndarray:
    from intoer_app.embed.preprocess import to_input

    h, w = (int(v) for v in bundle.manifest["input"]["size_hw"])
    return to_input(image, (h, w))[None]


def time_onnx(bundle, image: np.ndarray, repeats: int = 60, warmup: int = 5, threads: int = 1) -> dict:
    """Median/p95 ms of the ONNX run alone (one preprocessed frame), the time GMAC/s is
    computed from: ``embed()`` also resizes and codes, which is not network compute."""
    sess = _session(bundle.onnx_path, threads)
    feed = {bundle.manifest["input"]["name"]: _network_input(bundle, image)}
    for _ in range(warmup):
        sess.run(None, feed)
    ms = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sess.run(None, feed)
        ms.append(1000.0 * (time.perf_counter() - t0))
    p50, p95 = percentiles(ms)
    return {"p50": p50, "p95": p95, "n": repeats}


def _macs(op: str, ins: list[list[int] | None], out: list[int] | None) -> int:
    """MACs of one Conv/MatMul/Gemm node from its tensor shapes (0 for other ops)."""
    if out is None:
        return 0
    if op in ("Conv", "ConvInteger", "QLinearConv"):
        w = ins[3] if op == "QLinearConv" else ins[1]
        return math.prod(out) * math.prod(w[1:]) if w else 0  # w: Cout, Cin/group, kH, kW
    if op in ("MatMul", "MatMulInteger", "QLinearMatMul", "Gemm"):
        a = ins[0]
        return math.prod(out) * int(a[-1]) if a else 0
    return 0


def _gmacs_from_onnx(onnx_path: Path) -> float:
    import onnx
    from onnx import shape_inference

    model = shape_inference.infer_shapes(onnx.load(str(onnx_path)))
    g = model.graph
    shapes: dict[str, list[int]] = {t.name: list(t.dims) for t in g.initializer}
    for vi in list(g.input) + list(g.value_info) + list(g.output):
        dims = vi.type.tensor_type.shape.dim
        shapes[vi.name] = [d.dim_value if d.dim_value > 0 else 1 for d in dims]  # batch 'n' -> 1
    total = 0
    for node in g.node:
        total += _macs(node.op_type, [shapes.get(i) for i in node.input], shapes.get(node.output[0]))
    return total / 1e9


def _gmacs_from_profile(bundle) -> float:
    """Run the unoptimized graph once with onnxruntime profiling and read every node's
    input/output shapes from the profile (needs no ``onnx`` package)."""
    with tempfile.TemporaryDirectory(prefix="intoer-ortprof-") as tmp:
        sess = _session(bundle.onnx_path, 1, Path(tmp))
        size = [int(v) for v in bundle.manifest["input"]["size_hw"]]
        sess.run(None, {bundle.manifest["input"]["name"]: np.zeros((1, 3, *size), np.float32)})
        events = json.loads(Path(sess.end_profiling()).read_text())
    total = 0
    for ev in events:
        args = ev.get("args", {}) if ev.get("cat") == "Node" else {}
        if "op_name" not in args:
            continue
        shape = lambda d: next(iter(d.values()), None)  # noqa: E731  {"float": [1, 3, 224, 224]}
        ins = [shape(d) for d in args.get("input_type_shape", [])]
        outs = [shape(d) for d in args.get("output_type_shape", [])]
        total += _macs(args["op_name"], ins, outs[0] if outs else None)
    return total / 1e9


def onnx_gmacs(bundle) -> tuple[float | None, str]:
    """(GMACs per frame, how it was found): the ``onnx`` graph with shape inference when
    ``onnx`` is installed, else the manifest's record, else an onnxruntime profile of the
    unoptimized graph; (None, reason) when none works."""
    reason = "onnx not installed"
    try:
        return _gmacs_from_onnx(bundle.onnx_path), "onnx graph shapes (Conv/MatMul/Gemm)"
    except ImportError:
        pass
    except Exception as exc:  # a graph onnx cannot infer: try the other ways
        reason = f"onnx shape inference failed ({type(exc).__name__})"
    m = bundle.manifest
    cost = m.get("cost") if isinstance(m.get("cost"), dict) else {}
    for key, scale in (("gmacs", 1.0), ("macs", 1e-9)):
        val = m.get(key, cost.get(key))
        if isinstance(val, (int, float)):
            return float(val) * scale, "models/manifest.json"
    try:
        return _gmacs_from_profile(bundle), "onnxruntime profile of the QDQ graph (Conv/MatMul/Gemm)"
    except Exception as exc:
        return None, f"not counted: {reason}, none in the manifest, profile failed ({type(exc).__name__})"


# ---------------------------------------------------------------- route files

def tiled_codes(codes: np.ndarray, n: int, seed: int = 0, jitter: int = 2,
                chunk: int = 2048) -> Iterator[np.ndarray]:
    """``n`` rows of ``codes`` repeated end to end, each row moved by a seeded uniform
    +-``jitter`` code levels (clipped to 0..255), in chunks so 100k rows never sit in
    memory at once. Perturbed so the copies of a tile are not byte-identical."""
    codes = np.asarray(codes, np.uint8)
    if codes.ndim != 2 or codes.shape[0] == 0:
        raise ValueError(f"tiled_codes: want a non-empty (frames, dim) array, got {codes.shape}")
    rng = np.random.default_rng(seed)
    for start in range(0, n, chunk):
        idx = np.arange(start, min(start + chunk, n)) % codes.shape[0]
        block = codes[idx]
        if jitter:
            noise = rng.integers(-jitter, jitter + 1, size=block.shape, dtype=np.int16)
            block = np.clip(block.astype(np.int16) + noise, 0, 255).astype(np.uint8)
        yield block


def write_tiled_route(path: Path, codes: np.ndarray, n: int, embedder, *, seed: int = 0,
                      jitter: int = 2, fps: float = FPS) -> Path:
    """A finished route file of ``n`` frames tiled from ``codes`` (no thumbnails: the
    camera path is not what is measured here), recorded at ``fps``."""
    from intoer_app.route.store import RouteWriter

    writer = RouteWriter(Path(path), manifest_sha256=embedder.manifest_sha256, dim=embedder.dim,
                         camera="bench:tiled", name=f"bench {n} frames",
                         extra_meta={"bench": {"tiled_from": int(len(codes)), "jitter": jitter, "seed": seed}})
    try:
        i = 0
        for block in tiled_codes(codes, n, seed, jitter):
            for row in block:
                writer.add_frame(i / fps, row)
                i += 1
    except BaseException:
        writer.abort()
        raise
    return writer.finish(embedder.decode)


def route_file_bytes(path: Path) -> int:
    """Size of a route file with any WAL/SHM side files left beside it."""
    from intoer_app.route.store import route_file_paths

    return sum(p.stat().st_size for p in route_file_paths(path) if p.exists())


# ---------------------------------------------------------------- matching (one length)

def measure_route(route_path: Path, queries: np.ndarray, pushes: int, warmup: int,
                  budget_s: float, model_dir: Path | None = None, params=None) -> dict:
    """Load ``route_path`` with ``build_pipeline`` (timed: the navigation start-up, model
    load excluded), then ``warmup`` untimed pushes (the window fills) and up to ``pushes``
    timed ``matcher.push`` calls of ``queries`` (uint8 codes, cycled), within ``budget_s``.
    ``params``: the ``FlowParams`` (None: the shipped defaults)."""
    from intoer_app.embed.embedder import Embedder
    from intoer_app.match import FlowParams
    from intoer_app.nav.assemble import build_pipeline

    t_start = time.perf_counter()
    emb = Embedder(model_dir, threads=1)
    t0 = time.perf_counter()
    pipe = build_pipeline(Path(route_path), embedder=emb, matcher="online", params=params or FlowParams())
    load_s = time.perf_counter() - t0
    rss_load, _ = rss_mb()
    matcher = pipe.core.matcher
    queries = np.asarray(queries, np.uint8)  # decoded one at a time, as a live walk does
    ms: list[float] = []
    warm_s = 0.0
    stopped = None
    for k in range(warmup + pushes):
        last = ms[-1] / 1000.0 if ms else 0.0
        if time.perf_counter() - t_start + last > budget_s:
            stopped = f"stopped at push {k} of {warmup + pushes}: time budget {budget_s:.0f} s"
            break
        d = np.ascontiguousarray(emb.decode(queries[k % len(queries)][None])[0], np.float32)
        t0 = time.perf_counter()
        matcher.push(d, k / FPS)
        dt = 1000.0 * (time.perf_counter() - t0)
        if k >= warmup:
            ms.append(dt)
        else:
            warm_s += dt / 1000.0
    p50, p95 = percentiles(ms)
    _, peak = rss_mb()
    return {"frames": int(len(pipe.route.codes)), "route_load_s": load_s, "rss_after_load_mb": rss_load,
            "match_ms_p50": p50, "match_ms_p95": p95, "pushes": len(ms), "warmup": warmup,
            "match_warmup_s": warm_s,
            "peak_rss_mb": peak, "blas_threads": blas_threads(), "stopped": stopped,
            "error": None if ms else (stopped or "no push timed")}


def measure_route_subprocess(route_path: Path, queries: np.ndarray, pushes: int, warmup: int,
                             max_seconds: float, model_dir: Path | None = None) -> dict:
    """:func:`measure_route` in a fresh interpreter with every BLAS/OpenMP pool at one
    thread. Never raises for the length's own failures: a MemoryError, a kill (out of
    memory) or running past ``max_seconds`` comes back as ``{"error": reason}``."""
    with tempfile.TemporaryDirectory(prefix="intoer-bench-") as tmp:
        qpath, out = Path(tmp) / "queries.npy", Path(tmp) / "result.json"
        np.save(qpath, np.asarray(queries, np.uint8))
        env = dict(os.environ, **{k: "1" for k in THREAD_ENV})
        pkg_root = str(Path(__file__).resolve().parents[2])
        env["PYTHONPATH"] = os.pathsep.join(p for p in (pkg_root, env.get("PYTHONPATH")) if p)
        cmd = [sys.executable, "-m", "intoer_app.evaluation.bench", "--route", str(route_path),
               "--queries", str(qpath), "--out", str(out), "--pushes", str(pushes),
               "--warmup", str(warmup), "--budget-s", str(max(1.0, 0.9 * max_seconds - 2.0))]
        if model_dir is not None:
            cmd += ["--model-dir", str(model_dir)]
        try:
            proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=max_seconds)
        except subprocess.TimeoutExpired:
            return {"error": f"exceeded --max-seconds {max_seconds:g}"}
        if out.is_file():
            return json.loads(out.read_text())
        if proc.returncode < 0:
            why = " (out of memory?)" if proc.returncode == -9 else ""
            return {"error": f"measuring process killed by signal {-proc.returncode}{why}"}
        tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        return {"error": f"measuring process failed (exit {proc.returncode}): {tail[:200]}"}


# ---------------------------------------------------------------- end to end

def loop_fps(route_dir: Path, walk_dir: Path, work: Path, embedder, fps: float = FPS) -> dict:
    """Record ``route_dir`` into a route file (``record_route``, thumbnails and all), then
    navigate ``walk_dir`` replayed at full speed (``build_pipeline`` + ``run_walk``):
    frames per second of the walk, the start-up, and the stored bytes per route frame."""
    from intoer_app.capture.camera import frames
    from intoer_app.capture.replay import ImageFolderCamera
    from intoer_app.nav.assemble import build_pipeline
    from intoer_app.nav.walk import run_walk
    from intoer_app.route.recorder import record_route

    route_path = Path(work) / "recorded.sqlite"
    t0 = time.perf_counter()
    rec = record_route(frames(ImageFolderCamera(Path(route_dir), fps=fps)), embedder, route_path,
                       camera=f"folder:{route_dir}", name="bench recorded route")
    record_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    pipe = build_pipeline(route_path, embedder=embedder)
    build_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    walk = run_walk(frames(ImageFolderCamera(Path(walk_dir), fps=fps)), pipe.core)
    walk_s = time.perf_counter() - t0
    return {"route_path": str(route_path), "route_frames": rec["frames"], "record_s": record_s,
            "route_bytes_per_frame": route_file_bytes(route_path) / max(rec["frames"], 1),
            "build_s": build_s, "frames": walk.frames, "walk_s": walk_s,
            "fps": walk.frames / walk_s if walk_s > 0 else None}


# ---------------------------------------------------------------- child entry point

def _child(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="one route length of intoer bench (internal)")
    p.add_argument("--route", type=Path, required=True)
    p.add_argument("--queries", type=Path, required=True)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--pushes", type=int, required=True)
    p.add_argument("--warmup", type=int, default=0)
    p.add_argument("--budget-s", type=float, default=300.0)
    p.add_argument("--model-dir", type=Path, default=None)
    a = p.parse_args(argv)
    from intoer_app.errors import IntoerError
    from intoer_app.runtime import fix_mmap_threshold

    fix_mmap_threshold()  # as every intoer process does: the product's memory is measured
    try:
        res = measure_route(a.route, np.load(a.queries), a.pushes, a.warmup, a.budget_s, a.model_dir)
        rc = 0
    except MemoryError:
        res, rc = {"error": "MemoryError", "peak_rss_mb": rss_mb()[1]}, 3
    except IntoerError as exc:
        res, rc = {"error": str(exc)}, 2
    a.out.write_text(json.dumps(res))
    return rc


if __name__ == "__main__":
    sys.exit(_child())
