"""``intoer eval`` end to end on real data: every key written, values in range, cache used."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from intoer_app.commands import eval as eval_cmd
from intoer_app.errors import IntoerError
from intoer_app.evaluation.descriptors import folder_key

DATA = Path(__file__).resolve().parents[2] / "shared" / "datasets"
GP = DATA / "gardens_point_walking"
COR = DATA / "corridor"
UNIT = ("precision", "recall", "f1", "recall_at_1", "recall_at_100p", "auc_pr", "max_f1",
        "precision_within_5")
ALL_KEYS = set(eval_cmd.METRIC_KEYS) | {"ms_per_query", "matcher", "params"}

needs_data = pytest.mark.skipif(not (GP.is_dir() and COR.is_dir()), reason="../shared/datasets not present")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="intoer")
    eval_cmd.register(p.add_subparsers(dest="command", required=True))
    return p


def _eval(argv: list[str]) -> int:
    args = _parser().parse_args(["eval", *argv])
    return args.func(args)


@pytest.fixture(scope="module")
def cache(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("descriptors")


def _check(res: dict, n_queries: int) -> None:
    assert ALL_KEYS <= set(res), ALL_KEYS - set(res)
    for k in UNIT:
        assert res[k] is not None and 0.0 <= res[k] <= 1.0, (k, res[k])
    assert res["n_queries"] == n_queries
    assert 0 <= res["n_matched"] <= n_queries
    assert res["tp"] + res["fp"] == res["n_matched"]
    assert res["tp"] + res["fp"] + res["fn"] + res["tn"] == n_queries
    assert res["mean_index_error"] is None or res["mean_index_error"] >= 0
    assert res["ms_per_query"] > 0 and isinstance(res["params"], dict) and res["params"]
    # the operating point is on the swept curve, so it cannot beat the best point
    if res["f1"] is not None:
        assert res["max_f1"] >= res["f1"] - 1e-9


@needs_data
def test_eval_online_corridor_json_plots_and_cache(tmp_path: Path, cache: Path, capsys):
    out, plots = tmp_path / "r.json", tmp_path / "plots"
    argv = ["--db", str(COR / "ref"), "--query", str(COR / "query"), "--gt", str(COR / "gt_query_ref.csv"),
            "--json", str(out), "--plots", str(plots), "--cache-dir", str(cache)]
    assert _eval(argv) == 0
    printed = capsys.readouterr().out
    assert "precision" in printed and "recall@1" in printed
    res = json.loads(out.read_text())
    _check(res, 111)
    assert res["matcher_kind"] == "online" and not res["cached"]
    assert "c" in res["params"] and "window" in res["params"]
    # a usable descriptor: far better than chance (about 5/111 with +-2 frames)
    assert res["recall_at_1"] > 0.3
    for name in ("pr_curve.png", "similarity.png"):
        img = cv2.imread(str(plots / name))
        assert img is not None and img.shape[0] > 100
    # second run: descriptors from the cache, same answers
    assert _eval(argv) == 0
    res2 = json.loads(out.read_text())
    assert res2["cached"]
    for k in eval_cmd.METRIC_KEYS:
        assert res2[k] == res[k]


@needs_data
def test_eval_online_gardens_point_route_change(tmp_path: Path, cache: Path):
    out = tmp_path / "gp.json"
    # seed 002 Fig. 18: the first third of the database removed
    assert _eval(["--db", str(GP / "day_left"), "--query", str(GP / "day_right"),
                  "--gt", str(GP / "gt_aligned_pm2.csv"), "--drop-db", "0:66",
                  "--json", str(out), "--cache-dir", str(cache)]) == 0
    res = json.loads(out.read_text())
    _check(res, 200)
    assert res["n_route"] == 134 and res["drop_db"] == [0, 66]
    assert res["n_with_match"] < 200 - 60  # queries of the dropped part have no true match


@needs_data
def test_eval_seqslam_corridor(tmp_path: Path, cache: Path):
    out = tmp_path / "s.json"
    assert _eval(["--db", str(COR / "ref"), "--query", str(COR / "query"), "--gt", str(COR / "gt_query_ref.csv"),
                  "--matcher", "seqslam", "--json", str(out), "--cache-dir", str(cache)]) == 0
    res = json.loads(out.read_text())
    _check(res, 111)
    assert res["matcher"] == "seqslam" and res["params"]["ds"] == 10
    assert res["recall_at_1"] > 0.2


@needs_data
def test_eval_rejects_mismatched_gt(tmp_path: Path, cache: Path):
    gt = tmp_path / "short.csv"
    gt.write_text("query_index,db_index_lo,db_index_hi\n0,0,2\n1,0,3\n")
    with pytest.raises(IntoerError) as err:
        _eval(["--db", str(COR / "ref"), "--query", str(COR / "query"), "--gt", str(gt),
               "--matcher", "seqslam", "--cache-dir", str(cache)])
    assert str(gt) in str(err.value) and "\n" not in str(err.value)


def test_bad_flags():
    with pytest.raises(SystemExit):
        _parser().parse_args(["eval", "--db", "a", "--query", "b", "--gt", "c", "--drop-db", "5:2"])
    with pytest.raises(SystemExit):
        _parser().parse_args(["eval", "--db", "a", "--query", "b", "--gt", "c", "--c", "big"])


def test_cache_key_tracks_files_and_model(tmp_path: Path):
    folder = tmp_path / "imgs"
    folder.mkdir()
    for i in range(3):
        cv2.imwrite(str(folder / f"{i:03d}.png"), np.full((20, 20, 3), i * 40, np.uint8))
    files = sorted(folder.iterdir())
    k1 = folder_key(folder, files, "model-a")
    assert folder_key(folder, files, "model-a") == k1
    assert folder_key(folder, files, "model-b") != k1
    cv2.imwrite(str(files[1]), np.full((20, 21, 3), 7, np.uint8))  # content (size) changes
    assert folder_key(folder, files, "model-a") != k1
