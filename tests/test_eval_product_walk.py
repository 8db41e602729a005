"""One evaluation path: ``intoer eval``, ``match_accuracy.run_pair`` and the studies give
exactly what ``record_route`` + ``build_pipeline`` + ``run_walk`` give on the same frames.

Real parts throughout: the shipped onnxruntime model, SQLite route files in a temp
folder, the first 40 Gardens Point frames (linked, not copied, into a temp folder).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from conftest import dataset
from intoer_app.capture.camera import frames
from intoer_app.capture.replay import ImageFolderCamera, list_images
from intoer_app.commands import eval as eval_cmd
from intoer_app.embed.embedder import Embedder
from intoer_app.errors import ConfigError
from intoer_app.evaluation.embed_cache import CachedEmbedder
from intoer_app.evaluation.product_walk import FolderFrames, folder_fps, product_walk, walk_rows
from intoer_app.nav.assemble import build_pipeline
from intoer_app.nav.walk import run_walk
from intoer_app.route.recorder import record_route
from intoer_app.route.store import load_route

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
N = 40


@pytest.fixture(scope="module")
def embedder() -> Embedder:
    return Embedder()


@pytest.fixture(scope="module")
def gp40(tmp_path_factory) -> tuple[Path, Path, Path]:
    """day_left / day_right frames 0..39 as folders of links, and their GT (clipped)."""
    gp = dataset("gardens_point_walking")
    base = tmp_path_factory.mktemp("gp40")
    for side in ("day_left", "day_right"):
        (base / side).mkdir()
        for f in list_images(gp / side)[:N]:
            (base / side / f.name).symlink_to(f)
    rows = (gp / "gt_aligned_pm2.csv").read_text().splitlines()
    gt = [rows[0]]
    for line in rows[1:N + 1]:
        q, lo, hi = (int(v) for v in line.split(","))
        gt.append(f"{q},{min(lo, N - 1)},{min(hi, N - 1)}")
    (base / "gt.csv").write_text("\n".join(gt) + "\n")
    return base / "day_left", base / "day_right", base / "gt.csv"


def _reference(db: Path, query: Path, embedder, tmp: Path, keep=None, matcher: str = "online"):
    """The product, wired by hand: ``intoer record --fps 1`` then ``intoer navigate --fps 1``
    (a cut route renumbered to contiguous times, as a recording made in one go)."""
    kept = [f for f in frames(ImageFolderCamera(db, fps=1.0)) if keep is None or f.seq in keep]
    for k, f in enumerate(kept):
        f.timestamp = float(k)
    route = tmp / f"ref_{len(kept)}.sqlite"
    record_route(iter(kept), embedder, route)
    pipe = build_pipeline(route, embedder=embedder, matcher=matcher)
    log = run_walk(frames(ImageFolderCamera(query, fps=1.0)), pipe.core)
    pred = np.array(log.predicted_indices())
    conf = np.array([s.match.confidence if s.match else 0.0 for s in log.steps])
    best = np.array([s.match.best_index if s.match else -1 for s in log.steps])
    return pred, conf, best, load_route(route)


def _eval(argv: list[str]) -> dict:
    p = argparse.ArgumentParser(prog="intoer")
    eval_cmd.register(p.add_subparsers(dest="command", required=True))
    args = p.parse_args(["eval", *argv])
    assert args.func(args) == 0
    return json.loads(args.json.read_text())


def test_eval_and_run_pair_answer_as_build_pipeline_and_run_walk(gp40, embedder, tmp_path, monkeypatch):
    import match_accuracy as ma

    db, query, gt = gp40
    pred, conf, best, _ = _reference(db, query, embedder, tmp_path)
    res = _eval(["--db", str(db), "--query", str(query), "--gt", str(gt),
                 "--json", str(tmp_path / "e.json"), "--cache-dir", str(tmp_path / "cache")])
    per = res["per_query"]
    assert per["db_index"] == pred.tolist()
    assert per["best_db_index"] == best.tolist()
    np.testing.assert_array_equal(per["confidence"], conf)
    monkeypatch.setitem(ma.PAIRS, "gp40", (str(db), str(query), str(gt), None, "test"))
    r = ma.run_pair(CachedEmbedder(embedder), "gp40", "online", ma.FlowParams())
    ans = r["answers"]
    np.testing.assert_array_equal(ans.pred, pred)
    np.testing.assert_array_equal(ans.conf, conf)
    np.testing.assert_array_equal(ans.best, best)
    assert r["f1"] == res["f1"] and r["N"] == N
    # the second run reads every code from the on-disk cache: the network does not run
    again = _eval(["--db", str(db), "--query", str(query), "--gt", str(gt),
                   "--json", str(tmp_path / "e2.json"), "--cache-dir", str(tmp_path / "cache")])
    assert again["cached"] and not res["cached"] and again["per_query"] == per


def test_drop_db_records_the_cut_route_in_one_go(gp40, embedder, tmp_path):
    db, query, gt = gp40
    keep = set(range(N)) - set(range(15, 25))
    pred, conf, _, ref_route = _reference(db, query, embedder, tmp_path, keep=keep)
    ans = product_walk(FolderFrames(db, sorted(keep)), FolderFrames(query), CachedEmbedder(embedder))
    # contiguous times: nothing in the route file marks where the frames were cut
    np.testing.assert_array_equal(ans.route.timestamps, np.arange(N - 10, dtype=float))
    np.testing.assert_array_equal(ans.route_seq, sorted(keep))
    np.testing.assert_array_equal(ans.pred, pred)
    np.testing.assert_array_equal(ans.conf, conf)
    res = _eval(["--db", str(db), "--query", str(query), "--gt", str(gt), "--drop-db", "15:25",
                 "--json", str(tmp_path / "d.json"), "--no-cache"])
    assert res["n_route"] == N - 10
    assert res["per_query"]["db_index"] == ans.pred_seq().tolist()


def test_refused_frames_are_skipped_as_the_device_skips_them(gp40, embedder, tmp_path):
    db, query, _ = gp40
    dark = tmp_path / "dark"
    dark.mkdir()
    black = np.full((540, 960, 3), 1, np.uint8)  # too dark to match
    for side, folder in (("db", db), ("q", query)):
        (dark / side).mkdir()
        for k, f in enumerate(list_images(folder)[:12]):
            (dark / side / f"{k:03d}.jpg").symlink_to(f)
        cv2.imwrite(str(dark / side / "005b.png"), black)  # sorts between 005 and 006
    ans = product_walk(FolderFrames(dark / "db"), FolderFrames(dark / "q"), CachedEmbedder(embedder))
    assert 6 not in ans.route_seq.tolist() and len(ans.route_seq) == 12
    assert ans.skipped.tolist() == [k == 6 for k in range(13)]
    assert ans.pred[6] == -1 and ans.conf[6] == 0.0 and ans.best[6] == -1
    assert sum(s.match is not None for s in ans.log.steps) == 12


def test_rows_path_equals_the_product_path_and_offline_answers_whole_walk(gp40, embedder):
    db, query, _ = gp40
    emb = CachedEmbedder(embedder)
    online = product_walk(FolderFrames(db), FolderFrames(query), emb, keep_descriptors=True)
    rows = walk_rows(online.route_desc, online.walk_desc)
    np.testing.assert_array_equal(rows.pred, online.pred)
    np.testing.assert_array_equal(rows.conf, online.conf)
    off = product_walk(FolderFrames(db), FolderFrames(query), emb, matcher="offline")
    direct = build_offline(online)
    assert off.pred.tolist() == direct and off.log.cues == []


def build_offline(ans) -> list[int]:
    from intoer_app.match import make_matcher

    r = ans.route
    m = make_matcher("offline", ans.route_desc, r.mean, r.std, route_times=r.timestamps)
    return [-1 if x.route_index is None else x.route_index for x in m.run(ans.walk_desc)]


def test_code_cache_is_the_network(embedder, tmp_path):
    gp = dataset("gardens_point_walking")
    images = [cv2.imread(str(f)) for f in list_images(gp / "night_right")[:3]]
    first = CachedEmbedder(embedder, store=tmp_path)
    codes = [first.embed(im) for im in images + images]
    assert first.computed == 3
    second = CachedEmbedder(embedder, store=tmp_path)
    for im, c in zip(images, codes):
        np.testing.assert_array_equal(second.embed(im), embedder.embed(im))
        np.testing.assert_array_equal(second.embed(im), c)
    assert second.computed == 0


def test_folder_fps_rule(tmp_path):
    assert folder_fps(tmp_path) == 1.0
    (tmp_path / "fps.txt").write_text("4\n")
    assert folder_fps(tmp_path) == 4.0
    (tmp_path / "fps.txt").write_text("fast")
    with pytest.raises(ConfigError, match=str(tmp_path / "fps.txt")):
        folder_fps(tmp_path)
