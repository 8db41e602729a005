"""`intoer record` ends on SIGTERM and SIGHUP exactly as on Ctrl-C (route finished, every
frame read kept), and what a killed recording leaves never blocks the next one.

Real signals to a real `intoer record` process replaying real corridor images at their
recorded rate; real SIGKILL; route files read back with SQLite.
"""

from __future__ import annotations

import json
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO, checkout_env, dataset
from intoer_app.route.recovery import unfinished_frames
from intoer_app.route.store import RouteWriter, route_summary

FPS = 10.0


def start_record(camera: str, out: Path, *extra: str) -> subprocess.Popen:
    env = checkout_env()
    return subprocess.Popen([sys.executable, "-m", "intoer_app.cli", "record", "--camera", camera,
                             "--out", str(out), *extra], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, cwd=REPO)


def committed_frames(route: Path) -> int:
    try:
        db = sqlite3.connect(f"file:{route}?mode=ro", uri=True, timeout=0.5)
        try:
            return db.execute("SELECT count(*) FROM frames").fetchone()[0]
        finally:
            db.close()
    except sqlite3.Error:
        return 0


def wait_for(cond, timeout: float = 120.0) -> None:
    t0 = time.monotonic()
    while not cond():
        assert time.monotonic() - t0 < timeout, "timed out"
        time.sleep(0.02)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP],
                         ids=["SIGINT", "SIGTERM", "SIGHUP"])
def test_stop_signal_finishes_the_route_with_every_frame(tmp_path, sig):
    ref = dataset("corridor", "ref")
    route = tmp_path / "r.sqlite"
    proc = start_record(f"folder:{ref}", route, "--paced", "--fps", str(FPS))
    try:
        wait_for(lambda: committed_frames(route) >= 12)
        seen = committed_frames(route)
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    summary = json.loads(out.strip().splitlines()[-1])
    info = route_summary(route)
    assert info["complete"] is True
    assert info["frames"] == summary["frames"] >= seen
    assert summary["frames"] < 111  # it did stop early
    db = sqlite3.connect(route)
    ts = np.array([r[0] for r in db.execute("SELECT timestamp FROM frames ORDER BY idx")])
    db.close()
    # Frames 0..n-1 of the walk, none missing at the end or in between.
    assert np.allclose(ts, np.arange(len(ts)) / FPS)


def test_kill_in_the_first_second_does_not_block_the_name(tmp_path):
    ref = dataset("corridor", "ref")
    route = tmp_path / "r.sqlite"
    # 4 s between frames: nothing is committed before the second frame, so a kill
    # anywhere in the first seconds leaves a file without frames.
    proc = start_record(f"folder:{ref}", route, "--paced", "--fps", "0.25")
    try:
        wait_for(route.exists)
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=60)
    finally:
        proc.kill()
    # What the kill left: an empty file, a schema without meta, or meta and no frames.
    assert unfinished_frames(route) == 0
    proc = start_record(f"folder:{ref}", route)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert json.loads(out.strip().splitlines()[-1])["frames"] == 111
    assert route_summary(route)["complete"] is True


# killed inside SQLite's first transaction on the file, with pages already written:
# the file and a hot rollback journal (1 in 12 kills in the first instant left this)
_KILLED_IN_FIRST_TRANSACTION = r"""
import os, sqlite3, sys
db = sqlite3.connect(sys.argv[1], isolation_level=None)
db.execute("PRAGMA cache_size=1")
db.execute("BEGIN")
db.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
for i in range(200):
    db.execute("INSERT INTO meta VALUES (?, ?)", (str(i), "x" * 4000))
os._exit(0)
"""


@pytest.mark.parametrize("kind", ["empty_file", "one_frame", "hot_journal"])
def test_worthless_leftovers_are_cleared(tmp_path, kind):
    from intoer_app.embed.embedder import Embedder

    ref = dataset("corridor", "ref")
    route = tmp_path / "r.sqlite"
    if kind == "empty_file":
        route.write_bytes(b"")  # killed before SQLite wrote a page
    elif kind == "hot_journal":
        subprocess.run([sys.executable, "-c", _KILLED_IN_FIRST_TRANSACTION, str(route)], check=True)
        assert Path(f"{route}-journal").exists()
    else:
        emb = Embedder()
        w = RouteWriter(route, manifest_sha256=emb.manifest_sha256, dim=emb.dim)
        w.add_frame(0.0, np.zeros(emb.dim, np.uint8))
        w.abort()
    proc = start_record(f"folder:{ref}", route)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert route_summary(route)["frames"] == 111


def test_interrupted_recording_with_frames_is_finished_and_kept(tmp_path):
    """Someone's walk is there: it is finished (so it can be navigated) and the name
    stays taken, with one line saying so."""
    from intoer_app.embed.embedder import Embedder

    ref = dataset("corridor", "ref")
    emb = Embedder()
    route = tmp_path / "r.sqlite"
    w = RouteWriter(route, manifest_sha256=emb.manifest_sha256, dim=emb.dim)
    rng = np.random.default_rng(1)
    for i in range(5):
        w.add_frame(i / FPS, rng.integers(0, 255, emb.dim, dtype=np.uint8))
    w.abort()
    proc = start_record(f"folder:{ref}", route)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 2
    errors = [ln for ln in err.splitlines() if ln.startswith("intoer: error:")]
    assert len(errors) == 1 and "r.sqlite" in errors[0] and "5 frames" in errors[0], err
    assert "Traceback" not in err
    info = route_summary(route)
    assert info["complete"] is True and info["frames"] == 5


def test_a_file_that_is_not_a_route_is_left_alone(tmp_path):
    ref = dataset("corridor", "ref")
    route = tmp_path / "r.sqlite"
    route.write_text("my notes, not a route\n")
    proc = start_record(f"folder:{ref}", route)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 2 and "already exists" in err
    assert route.read_text() == "my notes, not a route\n"
