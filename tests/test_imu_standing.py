"""Standing still, told by the camera's IMU (``Frame.motion``): the summary per frame
(``capture/motion.py``), the OAK and RealSense backends' accelerometer streams (fakes of
depthai and pyrealsense2: neither camera is attached here), the session record of it,
and the matcher holding a stop on a real walk (the shipped model, a SQLite route, real
Gardens Point frames) where the view alone lets the position run on."""

from __future__ import annotations

import csv
import math
from dataclasses import replace

import numpy as np
import pytest

from conftest import dataset
from test_live_fakes import FakeDai, FakeRs
from intoer_app.capture.frame import Frame, Motion
from intoer_app.capture.motion import MotionWindow
from intoer_app.capture.oak import OakCamera
from intoer_app.capture.realsense import RealSenseCamera
from intoer_app.capture.reconnect import Backoff
from intoer_app.capture.session import SessionWriter, load_session
from intoer_app.match.params import FlowParams
from intoer_app.match.standing import imu_standing

P = FlowParams()


def test_the_window_keeps_one_second_and_sums_up_the_magnitude():
    w = MotionWindow(window_s=1.0)
    assert w.at(0.0) is None
    for k in range(300):  # 3 s at 100 Hz: standing 1 s, then steps swinging |a| by 2 m/s^2
        t = k / 100
        swing = 2.0 * math.sin(2 * math.pi * 2.0 * t) if t >= 1.0 else 0.0
        w.add(t, 0.0, 0.0, 9.81 + swing)
    walking = w.at(2.99)
    assert walking.samples == 100 and walking.window_s == 1.0
    assert walking.accel_std == pytest.approx(2.0 / math.sqrt(2.0), rel=0.02)
    w2 = MotionWindow()
    for k in range(100):
        w2.add(k / 100, 0.0, 0.0, 9.81)
    assert w2.at(0.99).accel_std == pytest.approx(0.0, abs=1e-9)
    assert w2.at(5.0) is None  # a stalled stream says nothing, not "standing"


def test_a_verdict_needs_enough_readings():
    assert imu_standing(Motion(0.05, 100, 1.0), P.still_accel_std, P.still_accel_samples) is True
    assert imu_standing(Motion(1.4, 100, 1.0), P.still_accel_std, P.still_accel_samples) is False
    assert imu_standing(Motion(0.05, 5, 1.0), P.still_accel_std, P.still_accel_samples) is None
    assert imu_standing(None, P.still_accel_std, P.still_accel_samples) is None
    assert imu_standing(Motion(0.05, 100, 1.0), 0.0, P.still_accel_samples) is None  # 0 = never


def _frames(mode: str, n: int = 15) -> tuple[list[Frame], FakeDai]:
    dai = FakeDai(imu=mode)
    cam = OakCamera(width=64, height=48, fps=10, dai_module=dai)
    cam.open()
    frames = [cam.read() for _ in range(n)]
    cam.close()
    return frames, dai


def test_oak_frames_carry_the_accelerometer_summary():
    walking, dai = _frames("walk")
    assert dai.imu_nodes == 1
    last = walking[-1].motion
    assert last.samples >= 95 and last.accel_std > 1.0
    assert imu_standing(last, P.still_accel_std, P.still_accel_samples) is False
    standing, _ = _frames("stand")
    assert standing[-1].motion.accel_std < 0.1
    assert imu_standing(standing[-1].motion, P.still_accel_std, P.still_accel_samples) is True
    quiet, _ = _frames("none")
    assert all(f.motion is None for f in quiet)


@pytest.mark.parametrize("mode", ["fail", "xlink"])
def test_an_oak_whose_imu_fails_streams_without_it(mode, caplog):
    """"xlink": the IMU's refusal reads like a lost link, but colour alone starts, so
    the link is there and the camera streams."""
    frames, dai = _frames(mode)
    assert len(frames) == 15 and all(f.image is not None and f.motion is None for f in frames)
    assert dai.imu_nodes == 1 and dai.connects == 1
    assert caplog.text.count("starting without the IMU") == 1


def _rs_frames(mode: str, n: int = 15, bare: bool = False, **kw) -> tuple[list[Frame], FakeRs]:
    rs = FakeRs(imu=mode)
    rs.bare_colour = bare
    cam = RealSenseCamera("123", width=64, height=48, fps=10, rs_module=rs, **kw)
    cam.open()
    frames = [cam.read() for _ in range(n)]
    cam.close()
    return frames, rs


def test_realsense_frames_carry_the_accelerometer_summary():
    walking, rs = _rs_frames("walk", depth=True)
    assert ("accel",) in rs.enabled and rs.starts == 1  # one pipeline carries colour and the IMU
    last = walking[-1].motion
    assert last.samples >= P.still_accel_samples and last.accel_std > P.still_accel_std
    assert imu_standing(last, P.still_accel_std, P.still_accel_samples) is False
    assert walking[-1].depth is not None
    assert rs.streaming is None and rs.stops == 1
    standing, _ = _rs_frames("stand", bare=True)  # colour alone may come as a lone frame
    assert [f.image[0, 0, 0] for f in standing] == list(range(1, 16)) and standing[0].depth is None
    last = standing[-1].motion
    assert last.samples >= P.still_accel_samples and last.accel_std < P.still_accel_std
    assert imu_standing(last, P.still_accel_std, P.still_accel_samples) is True


@pytest.mark.parametrize("mode", ["none", "fail", "usb"])
def test_a_realsense_without_a_working_imu_streams_colour_once_warned(mode, caplog):
    """"none": a D435 (no motion module, found from its sensors, no accelerometer asked
    for); "fail": a D435i whose accelerometer stream will not start (colour is then
    started alone); "usb": the same with an error that reads like a lost link (colour
    alone starts, so the link is there). Through a reconnect it is neither retried nor
    warned about again."""
    rs = FakeRs(imu=mode, scripts=[["ok", "ok", "timeout"]])
    cam = RealSenseCamera(width=64, height=48, fps=10, rs_module=rs,
                          backoff=Backoff(initial_s=0.001, max_s=0.002))
    cam.open()
    frames = [cam.read() for _ in range(6)]
    cam.close()
    assert cam.reconnects == 1 and len(frames) == 6
    assert all(f.image.shape == (48, 64, 3) and f.motion is None for f in frames)
    assert caplog.text.count("starting without the IMU") == 1
    assert rs.enabled.count(("accel",)) == (mode != "none")  # tried once, on the first start
    assert rs.starts == 2 and rs.stops == 2 and rs.streaming is None


def test_a_realsense_asked_for_no_imu_starts_no_accelerometer(caplog):
    frames, rs = _rs_frames("walk", imu=False)
    assert all(f.motion is None for f in frames) and ("accel",) not in rs.enabled
    assert rs.starts == 1 and "IMU" not in caplog.text


def test_a_realsense_reconnect_starts_the_window_afresh():
    """Readings from before the link was lost say nothing about the walker now: the first
    frame after the reconnect sums up only what the new accelerometer stream gave."""
    rs = FakeRs(imu="walk", scripts=[["ok"] * 15 + ["timeout"]])
    cam = RealSenseCamera(width=64, height=48, fps=10, rs_module=rs,
                          backoff=Backoff(initial_s=0.001, max_s=0.002))
    cam.open()
    before = [cam.read() for _ in range(15)]
    after = [cam.read() for _ in range(15)]
    cam.close()
    assert cam.reconnects == 1 and rs.starts == 2 and rs.stops == 2  # the old one was stopped
    assert before[-1].motion.samples >= 60
    per_frame = rs.ACCEL_HZ // 10 + 1
    assert after[0].motion.samples <= per_frame  # one frame interval of new readings
    assert after[-1].motion.samples >= 60 and after[-1].motion.accel_std > P.still_accel_std


def test_sessions_keep_the_motion_and_read_older_ones(tmp_path):
    img = np.zeros((8, 8, 3), np.uint8)
    w = SessionWriter(tmp_path / "s", kind="navigate", camera="oak")
    w.write_frame(Frame(0, 1.0, img, motion=Motion(0.0375, 97, 1.0)))
    w.write_frame(Frame(1, 1.1, img))
    w.close()
    rows = load_session(tmp_path / "s").frames
    assert rows[0].motion == Motion(0.0375, 97, 1.0) and rows[1].motion is None
    # a session written before the IMU columns
    path = tmp_path / "s" / "frames.csv"
    table = list(csv.reader(path.open()))
    with path.open("w", newline="") as fh:
        csv.writer(fh).writerows([r[:10] for r in table])
    assert [r.motion for r in load_session(tmp_path / "s").frames] == [None, None]


def test_a_stop_is_held_where_the_imu_says_the_walker_stands(tmp_path):
    """day_right 0..59 on a day_left 0..59 route, standing 15 frames at frame 30 (the
    frame repeated, as a camera held still sees it): with the IMU's verdict every answer
    during the stop is the stop's place; with the view alone the matcher cannot tell
    standing from walking on and gives the place up (no position) or runs on."""
    from intoer_app.embed.embedder import Embedder
    from intoer_app.evaluation.product_walk import FolderFrames, product_walk

    gp = dataset("gardens_point_walking")
    stop_at, stop = 30, 15
    walk_idx = list(range(stop_at + 1)) + [stop_at] * stop + list(range(stop_at + 1, 60))
    standing = [False] * (stop_at + 1) + [True] * stop + [False] * (60 - stop_at - 1)
    emb = Embedder()

    def walk(with_imu: bool):
        frames = FolderFrames(gp / "day_right", walk_idx)
        if with_imu:
            frames = (replace(f, motion=Motion(0.03 if s else 1.4, 100, 1.0))
                      for f, s in zip(frames, standing))
        return product_walk(FolderFrames(gp / "day_left", range(60)), frames, emb)

    during = slice(stop_at + 1 + 4, stop_at + 1 + stop)  # after the first few frames of it
    held = walk(True).pred[during]
    free = walk(False).pred[during]
    assert np.all(np.abs(held - stop_at) <= 2), held
    assert np.sum(np.abs(free - stop_at) <= 2) < held.size, free


def test_a_standing_walker_whose_view_is_blocked_is_not_told_off_route():
    """day_right 0..79 on a day_left 0..79 route; at frame 30 the walker stops for 20 s
    and the view is blocked (a bus pulls up in front of the camera: 20 frames of the
    corridor dataset, a place unlike the route). The camera alone takes that for leaving
    the route and says "Off route."; with the IMU saying the walker stands, the policy
    holds the track (``PolicySettings.imu_hold_s``): no "Off route.", not even to "where
    am I?" during the wait, and the landmark after the stop is still announced."""
    from intoer_app.embed.embedder import Embedder
    from intoer_app.evaluation.product_walk import FolderFrames, product_walk
    from intoer_app.nav.policy import PolicySettings
    from intoer_app.route.model import Landmark
    from intoer_app.speak.cue import CueKind

    gp, corridor = dataset("gardens_point_walking"), dataset("corridor", "query")
    stop_at, stop, n = 30, 20, 80
    views = list(FolderFrames(gp / "day_right", range(stop_at + 1))) \
        + list(FolderFrames(corridor, range(stop))) \
        + list(FolderFrames(gp / "day_right", range(stop_at + 1, n)))
    standing = [stop_at < k <= stop_at + stop for k in range(len(views))]
    ask = stop_at + 12  # "where am I?" 12 s into the wait
    emb = Embedder()
    marks = [Landmark(65, "door", "door 1")]

    def walk(motion: bool, policy=None):
        frames = [replace(f, seq=k, timestamp=float(k),
                          motion=Motion(0.03 if s else 1.4, 100, 1.0) if motion else None)
                  for k, (f, s) in enumerate(zip(views, standing))]
        res = product_walk(FolderFrames(gp / "day_left", range(n)), frames, emb, landmarks=marks,
                           policy=policy, buttons={ask: ["where_am_i"]})
        return [(c.frame, c.kind, c.text) for c in res.log.cues]

    def off(cues):
        return [q for q, k, _ in cues if k is CueKind.OFF_ROUTE]

    def answer(cues):
        return next(t for q, k, t in cues if k is CueKind.WHERE_AM_I)

    camera_alone = walk(False)
    assert off(camera_alone) and stop_at < off(camera_alone)[0] <= stop_at + stop, camera_alone
    no_hold = walk(True, PolicySettings(imu_hold_s=0))
    assert off(no_hold), no_hold  # the matcher's own answers do not hold the track
    held = walk(True)
    assert not off(held), held
    assert off(walk(True, PolicySettings(imu_hold_s=5))), "the hold is bounded"
    assert answer(camera_alone) == "Off route." and answer(held) != "Off route.", held
    assert [k for _, k, _ in held].count(CueKind.LANDMARK_REACHED) == 1, held


@pytest.mark.parametrize("backend", ["oak", "realsense"])
def test_a_camera_that_is_gone_is_not_taken_for_one_without_an_imu(backend, caplog):
    """The link lost: the start with the IMU fails, and so does colour alone. That is a
    lost camera, not a missing IMU: the reconnect tries both again, and the IMU is back
    with the camera, without a warning."""
    backoff = Backoff(initial_s=0.001, max_s=0.002)
    if backend == "oak":
        fake = FakeDai(imu="walk", scripts=[["ok", "xlink"]])
        cam = OakCamera(width=64, height=48, fps=10, dai_module=fake, backoff=backoff)
    else:
        fake = FakeRs(imu="walk", scripts=[["ok", "timeout"]])
        cam = RealSenseCamera(width=64, height=48, fps=10, rs_module=fake, backoff=backoff)
    cam.open()
    first = cam.read()
    if backend == "oak":
        fake.start_failures = 2  # the next connection attempt: both starts refused
    else:
        fake.connect_failures = 2
    after = [cam.read() for _ in range(12)]
    cam.close()
    assert first.motion is not None and cam.reconnects == 1
    assert after[-1].motion is not None and after[-1].motion.accel_std > P.still_accel_std
    assert "starting without the IMU" not in caplog.text
    if backend == "oak":
        assert fake.imu_nodes == 3  # the first start, the refused one, and the reconnect
