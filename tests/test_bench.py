"""``intoer bench`` on a tiny route: the measuring functions run and report every key.

No timing thresholds: timing targets belong to the benchmark's report, not to tests.
"""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from intoer_app.commands.bench import LENGTHS, BenchData, format_table, run_bench
from intoer_app.embed.embedder import Embedder
from intoer_app.evaluation import bench as B
from intoer_app.route.store import load_route

REQUIRED = ("embed_ms_p50", "embed_ms_p95", "embed_ms_p50_threads2", "embed_gmacs", "embed_gmacs_per_s",
            "route_bytes_per_frame", "loop_fps", "cpu_model", "cores", "blas_threads", "python_version",
            "numpy_version", "onnxruntime_version", "ortools_version", "opencv_version", "match_step", "route_source",
            "match_ms_p50_gp200")
PER_LENGTH = ("match_ms_p50", "match_ms_p95", "peak_rss_mb", "route_load_s")


@pytest.fixture(scope="module")
def embedder():
    return Embedder(threads=1)


def _codes(rng, n: int, dim: int) -> np.ndarray:
    return rng.integers(0, 256, (n, dim), dtype=np.uint8)


def test_tiled_codes_repeat_the_tile_within_the_jitter():
    codes = _codes(np.random.default_rng(0), 7, 16)
    rows = np.concatenate(list(B.tiled_codes(codes, 30, seed=3, jitter=2, chunk=4)))
    assert rows.shape == (30, 16) and rows.dtype == np.uint8
    diff = rows.astype(int) - codes[np.arange(30) % 7].astype(int)
    assert np.abs(diff).max() <= 2 and np.abs(diff).max() > 0
    again = np.concatenate(list(B.tiled_codes(codes, 30, seed=3, jitter=2, chunk=11)))
    assert np.array_equal(rows[:7], again[:7])  # seeded (chunking aside)
    exact = np.concatenate(list(B.tiled_codes(codes, 5, jitter=0)))
    assert np.array_equal(exact, codes[:5])


def test_measure_route_in_a_subprocess(tmp_path, embedder):
    rng = np.random.default_rng(1)
    path = B.write_tiled_route(tmp_path / "r.sqlite", _codes(rng, 50, embedder.dim), 300, embedder)
    assert len(load_route(path, embedder.manifest_sha256).codes) == 300
    m = B.measure_route_subprocess(path, _codes(rng, 20, embedder.dim), pushes=4, warmup=2, max_seconds=120)
    assert m["error"] is None, m
    assert m["frames"] == 300 and m["pushes"] == 4 and m["warmup"] == 2
    assert 0 < m["match_ms_p50"] <= m["match_ms_p95"]
    assert m["peak_rss_mb"] >= m["rss_after_load_mb"] > 0 and m["route_load_s"] > 0
    assert m["blas_threads"] in (1, None)  # pinned before numpy loads (None: no BLAS found)


def test_a_length_past_its_time_limit_is_reported_not_raised(tmp_path, embedder):
    path = B.write_tiled_route(tmp_path / "r.sqlite", _codes(np.random.default_rng(2), 10, embedder.dim),
                               20, embedder)
    m = B.measure_route_subprocess(path, _codes(np.random.default_rng(3), 5, embedder.dim), 5, 0, max_seconds=0.2)
    assert "max-seconds" in m["error"]


def test_gmacs_of_the_shipped_model(embedder):
    gmacs, source = B.onnx_gmacs(embedder.bundle)
    assert gmacs is not None and 0.01 < gmacs < 10, source


def _folder(path, rng, n: int):
    path.mkdir()
    for i in range(n):
        cv2.imwrite(str(path / f"{i:03d}.png"), rng.integers(0, 256, (120, 160, 3), dtype=np.uint8))
    return path


def test_run_bench_reports_every_key(tmp_path, embedder):
    rng = np.random.default_rng(4)
    data = BenchData(
        embed_images=[rng.integers(0, 256, (120, 160, 3), dtype=np.uint8) for _ in range(3)],
        embed_source="random frames", loop_route_dir=_folder(tmp_path / "route", rng, 8),
        loop_walk_dir=_folder(tmp_path / "walk", rng, 6), loop_source="random folders",
        route_codes=_codes(rng, 40, embedder.dim), query_codes=_codes(rng, 20, embedder.dim),
        route_source="random codes", gp_query_codes=_codes(rng, 34, embedder.dim))
    res = run_bench(data, tmp_path, lengths={"300": 300}, pushes=3, max_seconds=120, embed_repeats=3)
    for key in REQUIRED + tuple(f"{k}_300" for k in PER_LENGTH):
        assert key in res, key
    assert res["error_300"] is None and res["route_frames_300"] == 300 and res["match_pushes_300"] == 3
    for key in ("embed_ms_p50", "embed_ms_p95", "embed_ms_p50_threads2", "embed_gmacs", "embed_gmacs_per_s",
                "loop_fps", "route_bytes_per_frame", "match_ms_p50_300", "peak_rss_mb_300", "match_ms_p50_gp200"):
        assert isinstance(res[key], float) and res[key] > 0, key
    assert res["route_bytes_per_frame"] > embedder.dim  # the code, plus thumbnail and row
    assert res["loop_frames"] == 6 and isinstance(res["cores"], int) and res["cores"] >= 1
    for label in LENGTHS:  # not run: present, null, and saying why
        assert res[f"match_ms_p50_{label}"] is None and "not run" in res[f"error_{label}"]
    flat = json.loads(json.dumps(res))
    assert all(not isinstance(v, (dict, list)) for v in flat.values())
    table = format_table(res, ["300"])
    assert "random codes" in table and "gp200" in table and "300" in table

