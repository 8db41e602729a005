"""Speech budgeted by time, and outputs that match what was heard (issue 12, points 3-5).

A real walk (Gardens Point, shipped model, real route file with landmarks) navigated at
the folder default of 10 frames/s, so landmarks come 4 s apart: the case where cues
used to pile up, be cut after a fraction of a second, or say "ahead" as the walker
arrived. Speech is real espeak-ng, so the engine knows how long each sentence takes.
"""

from __future__ import annotations

import shutil

import pytest

from conftest import recorded_gp_walk
from intoer_app.cli import main
from intoer_app.evaluation.heard import heard_stats
from intoer_app.speak.sinks import read_timeline

pytestmark = pytest.mark.skipif(shutil.which("espeak-ng") is None, reason="needs espeak-ng")
N = 120



@pytest.fixture(scope="module")
def walked(tmp_path_factory):
    root = tmp_path_factory.mktemp("pacing")
    route, query = recorded_gp_walk(
        root, N, "20,door,main door\n60,crossing,crossing\n100,door,shop door\n")
    return route, query, root


def test_no_cue_is_cut_and_ahead_is_over_before_reached(walked, tmp_path, capsys):
    route, query, _ = walked
    capsys.readouterr()
    assert main(["navigate", "--route", str(route), "--camera", f"folder:{query}",
                 "--wav-out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    rows = read_timeline(tmp_path / "timeline.csv")
    h = heard_stats(rows, (N - 1) / 10.0)
    assert h["cut"] == 0, rows
    assert h["ahead_to_reached_s_min"] is None or h["ahead_to_reached_s_min"] >= 0.9
    reached = [r for r in rows if r["cue"] == "landmark_reached"]
    assert len(reached) == 3 and all(r["status"] == "played" for r in reached)
    # every landmark announced was announced in full before it was reached
    for r in rows:
        if r["cue"] == "landmark_ahead" and r["status"] == "played":
            nxt = next(x for x in reached if float(x["time_s"]) > float(r["time_s"]))
            assert float(r["time_s"]) + float(r["duration_s"]) < float(nxt["time_s"])

    # The console shows what the engine did with each cue, not what the policy issued.
    printed = [line for line in out.splitlines() if line.startswith("[")]
    assert len(printed) == len(rows)
    for r in rows:
        line = next(x for x in printed if r["text"] in x and r["cue"] in x)
        if r["status"] == "dropped":
            assert f"dropped ({r['reason']})" in line
        else:
            assert r["status"] in line


def test_demo_on_real_folders_prints_a_short_table_and_names_the_route(walked, tmp_path, capsys):
    _, query, root = walked
    capsys.readouterr()
    assert main(["demo", "--out", str(tmp_path), "--db", str(root / "ref"),
                 "--query", str(query), "--fps", "10"]) == 0
    out = capsys.readouterr().out
    lines = out.strip().splitlines()
    assert not out.lstrip().startswith("{") and len(lines) < 40
    assert "heard:" in out and "utterances" in out
    started = read_timeline(tmp_path / "timeline.csv")[0]
    assert started["text"].startswith("Navigation started. Route ref")
    assert "demo route" not in out
