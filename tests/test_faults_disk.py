"""A full disk while recording a route: `intoer record` in a real process whose files may
not grow past a size (``RLIMIT_FSIZE``: the kernel refuses the write as it does on a full
card, and SQLite reports it), real corridor images, the shipped model, the route file
read back with SQLite. The recording stops with one line naming the file, every frame
committed before it is kept, and `intoer route finish` makes it navigable."""

from __future__ import annotations

import resource
import signal
import sqlite3
import subprocess
import sys

from conftest import REPO, checkout_env, dataset
from intoer_app.route.store import load_route

LIMIT = 300_000  # bytes a file may grow to: room for a few dozen frames of 8192-byte codes


def _fill_at_limit() -> None:  # in the child, before it runs the CLI
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # the write fails with EFBIG instead
    resource.setrlimit(resource.RLIMIT_FSIZE, (LIMIT, LIMIT))


def intoer(*args: str, limited: bool = False) -> subprocess.CompletedProcess:
    env = checkout_env(PYTHONDONTWRITEBYTECODE="1")
    return subprocess.run([sys.executable, "-m", "intoer_app.cli", *args], capture_output=True,
                          text=True, env=env, cwd=REPO, timeout=300,
                          preexec_fn=_fill_at_limit if limited else None)


def test_a_full_disk_stops_the_recording_with_one_line_and_keeps_every_committed_frame(tmp_path):
    ref = dataset("corridor", "ref")
    route = tmp_path / "corridor.sqlite"
    done = intoer("record", "--camera", f"folder:{ref}", "--out", str(route), "--fps", "10", "--paced",
                  limited=True)
    assert done.returncode != 0, done.stdout + done.stderr
    errors = [line for line in done.stderr.splitlines() if str(route) in line]
    assert len(errors) == 1 and "cannot write the route" in errors[0], done.stderr
    assert "Traceback" not in done.stderr, done.stderr
    with sqlite3.connect(route) as db:  # what the file holds is what the line says is kept
        kept = db.execute("SELECT count(*) FROM frames").fetchone()[0]
    assert 0 < kept < len(list(ref.iterdir())), kept
    assert f"{kept} frames kept" in errors[0], errors[0]
    finished = intoer("route", "finish", str(route))
    assert finished.returncode == 0, finished.stdout + finished.stderr
    loaded = load_route(route)
    assert len(loaded) == kept and loaded.codes.shape[0] == kept and loaded.mean is not None
