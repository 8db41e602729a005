"""The GNSS gate through the whole CLI, with the receiver on a REAL pseudo-terminal:
``intoer record --gnss PORT`` of real Gardens Point day_left frames, then ``intoer
navigate --gnss PORT`` of the same stretch seen from the other side of the path
(day_right), each a subprocess running this checkout, with the shipped model.

Fix-to-frame timing cannot change the outcome, by construction:

- the receiver (``gnss_pty.FixStream``) repeats ONE constant fix, so a frame carries
  either no fix (before the reader had one) or exactly that fix; every stored fix and
  every walk fix is known without knowing when it arrived;
- the session folder (``--session-out``) records the fix each frame carried and the
  frame each cue was said at, so the assertions are stated from the first frame that
  carried a fix, whenever that was;
- the off-route walk's fix starts only once the navigator has localized
  ``LOCATED_BY`` frames (its ``--positions`` file, written as each frame is localized),
  because the camera must have found the walker first: a fix 1 km away from the very
  first frame means no position is ever found, and what is said then is "Route not
  found yet.", never "Off route." (which only leaves a position that was found). The
  frames are paced at the folder's 10 frames/s, like a camera's, so the fix has
  seconds, not milliseconds, to reach the remaining frames.

The run without a receiver (the camera's own cues) is the reference: a receiver on the
route changes none of its cues; one 1 km away leaves them unchanged until its first fix,
then says "Off route." within ``off_route_frames`` frames and no place after it.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from conftest import checkout_env, dataset, first_frames
from gnss_pty import FixStream, Receiver, gga
from intoer_app.capture.session import load_session
from intoer_app.nav.policy import PolicySettings
from intoer_app.route.store import load_route

N = 60  # frames: 6 s at the folder camera's 10 frames/s
FPS = "10"
# A: where the route was recorded (Gardens Point, Brisbane); B: 1 km north of it
LAT_A, LON_A = -27.4773, 153.0280
LAT_B = LAT_A + 1000.0 / 111_195.0
FIX_A, FIX_B = gga(LAT_A, LON_A, hdop=1.0), gga(LAT_B, LON_A, hdop=1.0)
# the camera alone fixes the position at frame 4 of this walk ("Main door ahead.";
# the reference run checks it is before this)
LOCATED_BY = 10
PLACE = {"landmark_ahead", "landmark_reached", "progress", "arrived", "back_on_route"}


def intoer(*args: str) -> subprocess.CompletedProcess:
    """The CLI in a subprocess running this checkout's code (not an installed copy)."""
    return subprocess.run([sys.executable, "-m", "intoer_app.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=180, env=checkout_env())


def at(fix, lat: float, lon: float) -> bool:
    return fix is not None and abs(fix.lat - lat) < 1e-5 and abs(fix.lon - lon) < 1e-5


def navigate(route, query, session, *extra):
    """``intoer navigate`` into a session folder: (process, session, cues as (frame,
    kind, text))."""
    nav = intoer("navigate", "--route", route, "--camera", f"folder:{query}", "--fps", FPS,
                 "--audio", "none", "--session-out", session, *extra)
    assert nav.returncode == 0, nav.stderr
    s = load_session(session)
    return nav, s, [(int(c["frame"]), c["kind"], c["text"]) for c in s.cues]


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    """The route recorded with a receiver at A, and the camera's own cues on the walk."""
    gp = dataset("gardens_point_walking")
    root = tmp_path_factory.mktemp("cli_gnss")
    ref = first_frames(gp / "day_left", root / "ref", N)
    query = first_frames(gp / "day_right", root / "query", N)
    (root / "landmarks.txt").write_text("40,door,main door\n")
    route = root / "route.sqlite"
    rx = Receiver(root / "gps-record")
    try:
        with FixStream(rx, FIX_A) as stream:
            rec = intoer("record", "--camera", f"folder:{ref}", "--fps", FPS, "--paced",
                         "--landmarks", root / "landmarks.txt", "--out", route,
                         "--gnss", rx.link)
    finally:
        rx.unplug()
    assert rec.returncode == 0, rec.stderr
    assert stream.sent > 0
    info = intoer("route", "info", "--json", route)
    assert info.returncode == 0, info.stderr
    info = json.loads(info.stdout)
    # every frame after the reader's first sentence has a fix (paced, 20 fixes a second);
    # the gate needs two
    assert info["frames"] == N and 2 <= info["frames_with_gnss"] <= N, info
    stored = [g for g in load_route(route).gnss if g is not None]
    assert len(stored) == info["frames_with_gnss"] and all(at(g, LAT_A, LON_A) for g in stored)

    _, s, cues = navigate(route, query, root / "camera-only")  # no receiver
    assert all(f.gnss is None for f in s.frames) and len(s.frames) == N
    kinds = [k for _, k, _ in cues]
    assert "off_route" not in kinds and "landmark_reached" in kinds and "arrived" in kinds
    assert min(q for q, k, _ in cues if k in PLACE) < LOCATED_BY
    return route, query, cues


def test_a_receiver_1_km_from_the_route_is_said_off_route_and_no_place_after(walk, tmp_path):
    route, query, camera_cues = walk
    positions = tmp_path / "positions.csv"

    def located() -> bool:  # rows of localized frames, after the header
        return positions.exists() and len(positions.read_text().splitlines()) > LOCATED_BY

    rx = Receiver(tmp_path / "gps")
    try:
        with FixStream(rx, FIX_B, start_when=located) as stream:
            nav, s, cues = navigate(route, query, tmp_path / "nav", "--paced", "--gnss", rx.link,
                                    "--positions", positions)
    finally:
        rx.unplug()
    assert stream.sent > 0
    fixes = [f.gnss for f in s.frames]
    assert len(fixes) == N
    first = next((q for q, g in enumerate(fixes) if g is not None), N)
    # what the frames carried: no fix until the camera had localized, then B to the end
    assert LOCATED_BY <= first and all(at(g, LAT_B, LON_A) for g in fixes[first:])
    off_frames = PolicySettings().off_route_frames
    assert N - first > off_frames, f"the fix reached only the last {N - first} frames"

    # until the receiver spoke, the camera's cues, a place among them
    before = [c for c in cues if c[0] < first]
    assert before == [c for c in camera_cues if c[0] < first]
    assert any(k in PLACE for _, k, _ in before)
    # then "Off route." within off_route_frames frames, and no place at all
    off = [(q, text) for q, k, text in cues if k == "off_route"]
    assert off, cues
    assert first <= off[0][0] < first + off_frames and off[0][1].startswith("Off route.")
    assert not [c for c in cues if c[0] >= first and c[1] in PLACE], cues
    assert "Off route." in nav.stdout


def test_a_receiver_on_the_route_leaves_the_camera_s_cues(walk, tmp_path):
    route, query, camera_cues = walk
    rx = Receiver(tmp_path / "gps")
    try:
        with FixStream(rx, FIX_A) as stream:
            _, s, cues = navigate(route, query, tmp_path / "nav", "--paced", "--gnss", rx.link)
    finally:
        rx.unplug()
    assert stream.sent > 0
    fixes = [f.gnss for f in s.frames]
    first = next((q for q, g in enumerate(fixes) if g is not None), N)
    # the walk carried A from the reader's first sentence on (paced: within a frame or two)
    assert first < N // 2 and all(at(g, LAT_A, LON_A) for g in fixes[first:])
    assert cues == camera_cues
    assert "off_route" not in [k for _, k, _ in cues]
