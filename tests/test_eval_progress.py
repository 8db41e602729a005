"""``intoer eval`` says how far it is while recording and while matching, and the bars
change nothing: the answers are those of the product path run without them."""

from __future__ import annotations

import argparse
import io
import json
from pathlib import Path

import numpy as np
import pytest

from conftest import dataset
from intoer_app.commands import eval as eval_cmd
from intoer_app.evaluation.progress import ProgressBar, counted


@pytest.fixture(scope="module")
def cache(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("codes")


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_bar_off_a_terminal_prints_a_line_every_interval_and_at_the_end():
    out, clock = io.StringIO(), Clock()
    with ProgressBar("navigate w", 100, out, every_s=10.0, clock=clock) as bar:
        for _ in range(100):
            clock.t += 0.5  # 50 s in all
            bar.update()
    lines = out.getvalue().splitlines()
    # at 10, 20, 30, 40 s while running, then the final line
    assert [ln.split("] ")[1].split()[0] for ln in lines] == ["20/100", "40/100", "60/100", "80/100", "100/100"]
    assert "eta" in lines[0] and "eta" not in lines[-1] and "\r" not in out.getvalue()


def test_counted_yields_the_same_items_and_counts_each_when_done():
    out = io.StringIO()
    seen = []
    for item in counted(iter("abc"), "x", 3, out, after="then the rest"):
        seen.append((item, out.getvalue()))
    assert [s[0] for s in seen] == ["a", "b", "c"] and all(s[1] == "" for s in seen)
    assert out.getvalue().splitlines() == ["x [" + "#" * 30 + "] 3/3   0.0s", "then the rest"]


def test_eval_shows_progress_while_matching_and_answers_are_unchanged(tmp_path, cache, capsys):
    cor = dataset("corridor")
    out = tmp_path / "r.json"
    p = argparse.ArgumentParser(prog="intoer")
    eval_cmd.register(p.add_subparsers(dest="command", required=True))
    args = p.parse_args(["eval", "--db", str(cor / "ref"), "--query", str(cor / "query"),
                         "--gt", str(cor / "gt_query_ref.csv"), "--json", str(out),
                         "--cache-dir", str(cache)])
    assert args.func(args) == 0
    err = capsys.readouterr().err
    assert "record ref [" in err and "] 111/111" in err
    navigate = [ln for ln in err.splitlines() if ln.startswith("navigate query (online) [")]
    assert navigate and navigate[-1].split("] ")[1].startswith("111/111")

    from intoer_app.embed.embedder import Embedder
    from intoer_app.evaluation.embed_cache import CachedEmbedder
    from intoer_app.evaluation.product_walk import FolderFrames, product_walk

    emb = CachedEmbedder(Embedder(), store=cache)
    ans = product_walk(FolderFrames(cor / "ref", list(range(111))), FolderFrames(cor / "query"), emb)
    res = json.loads(out.read_text())
    assert emb.computed == 0  # same images, same codes
    assert res["per_query"]["db_index"] == ans.pred_seq().tolist()
    np.testing.assert_allclose(res["per_query"]["confidence"], ans.conf)


def test_offline_eval_says_the_graph_is_being_solved(cache, capsys):
    cor = dataset("corridor")
    res = eval_cmd.evaluate_folders(cor / "ref", cor / "query", cor / "gt_query_ref.csv", "offline",
                                    cache=cache)
    err = capsys.readouterr().err
    assert "navigate query (offline) [" in err
    assert err.rstrip().endswith("match offline: one graph over the 111 walk frames")
    assert res["n_queries"] == 111
