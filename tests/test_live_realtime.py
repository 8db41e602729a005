"""The threaded real-time loop on the REAL navigation core (shipped ONNX model, real
route file, OR-Tools matcher) over real corridor images, with a cable pull and button
presses; the recorded session then replays to the identical cues and positions."""

from __future__ import annotations

import argparse
import dataclasses
import os
import threading
import time

import numpy as np
import pytest

from conftest import dataset
from intoer_app.capture.camera import frames
from intoer_app.capture.reconnect import Backoff, LinkLost, LiveCamera
from intoer_app.capture.replay import ImageFolderCamera
from intoer_app.capture.session import load_session, read_csv_rows
from intoer_app.capture.session_camera import SessionCamera
from intoer_app.commands import replay as replay_cmd
from intoer_app.inputs import KeyboardButtons
from intoer_app.nav.realtime import LatestSlot, RealtimeLoop
from intoer_app.speak.cue import CueKind


def test_latest_slot_keeps_only_the_newest():
    slot = LatestSlot()
    for i in range(5):
        slot.put(i)
    assert slot.take(0) == 4 and slot.dropped == 4
    assert slot.take(0.01) is None
    slot.close()
    assert slot.finished and slot.take(1.0) is None


class FlakyFolderCamera(LiveCamera):
    """Real images from a folder; the USB link 'drops' once before frame ``drop_at``."""

    def __init__(self, folder, drop_at: int, limit: int | None = None) -> None:
        super().__init__(backoff=Backoff(0.01, 2.0, 0.05))
        self.name = "flaky"
        self.inner = ImageFolderCamera(folder, fps=10.0)
        self.drop_at, self.limit, self.dropped_once, self.n = drop_at, limit, False, 0

    def _connect(self):
        self.inner.open()
        self.inner._i = self.n

    def _grab(self):
        if self.n == self.drop_at and not self.dropped_once:
            self.dropped_once = True
            raise LinkLost("X_LINK_ERROR (test cable pull)")
        if self.limit is not None and self.n >= self.limit:
            return None
        frame = self.inner.read()
        self.n += 1
        return frame

    def _disconnect(self):
        self.inner.close()


@pytest.fixture(scope="module")
def corridor_route(tmp_path_factory):
    from intoer_app.embed.embedder import Embedder
    from intoer_app.route.recorder import record_route

    ref = dataset("corridor", "ref")
    embedder = Embedder()
    path = tmp_path_factory.mktemp("route") / "corridor.sqlite"
    record_route(frames(ImageFolderCamera(ref)), embedder, path, camera="folder")
    return path, embedder


def _core(route_path, embedder):
    from intoer_app.nav.assemble import build_pipeline

    return build_pipeline(route_path, embedder=embedder).core


def test_live_session_replays_to_identical_cues_and_positions(corridor_route, tmp_path):
    from intoer_app.match.params import FlowParams
    from intoer_app.nav.policy import PolicySettings
    from intoer_app.capture.session import SessionWriter

    route_path, embedder = corridor_route
    query = dataset("corridor", "query")
    session = tmp_path / "walk"
    writer = SessionWriter(session, kind="navigate", camera="flaky", route_file=str(route_path),
                           model_sha256=embedder.manifest_sha256,
                           settings={"matcher": "online",
                                     "match": dataclasses.asdict(FlowParams()),
                                     "policy": dataclasses.asdict(PolicySettings())})
    r, w = os.pipe()
    rf, wf = os.fdopen(r, "r"), os.fdopen(w, "w")
    buttons = KeyboardButtons(stream=rf).start()
    camera = FlakyFolderCamera(query, drop_at=30, limit=60)
    spoken, hooks = [], []
    loop = RealtimeLoop(camera, _core(route_path, embedder), say=spoken.append, buttons=buttons,
                        session=writer, max_fps=20.0,
                        on_camera_event=lambda k, t: hooks.append(k))

    def press():  # a user pressing "repeat" then "where am I" during the walk
        time.sleep(1.0)
        wf.write("\n")
        wf.flush()
        time.sleep(0.8)
        wf.write("w\n")
        wf.flush()

    presser = threading.Thread(target=press)
    presser.start()
    stats = loop.run()
    presser.join()
    buttons.close()
    wf.close()
    rf.close()
    writer.close({"stats": stats.summary()})

    s = stats.summary()
    assert s["captured"] == 60 and s["localized"] + s["dropped"] == s["captured"]
    assert s["localized"] >= 15 and "end_to_end_ms" in s and "embed_ms" in s
    assert hooks == ["camera_lost", "camera_back"]
    kinds = [c.kind for c in spoken]
    assert CueKind.CAMERA_LOST in kinds and CueKind.CAMERA_BACK in kinds
    assert CueKind.WHERE_AM_I in kinds
    data = load_session(session)
    assert len(data.frames) == s["localized"] == len(data.positions)
    assert [e.kind for e in data.events].count("button") == 2
    assert sum(p[1] is not None for p in data.positions) > 0  # it did localize on the route

    # replay with a fresh core (new matcher and policy state), through the command
    out = tmp_path / "replayed"
    p = argparse.ArgumentParser()
    replay_cmd.register(p.add_subparsers())
    args = p.parse_args(["replay", str(session), "--out", str(out)])
    assert args.func(args) == 0
    assert read_csv_rows(out / "cues.csv") == read_csv_rows(session / "cues.csv")
    assert read_csv_rows(out / "positions.csv") == read_csv_rows(session / "positions.csv")
    assert len(read_csv_rows(out / "cues.csv")) == len(spoken)


def test_replay_detects_a_different_run(corridor_route, tmp_path):
    """The comparison can fail: a session whose recorded positions were altered."""
    from intoer_app.capture.session import SessionWriter
    from intoer_app.nav.realtime import replay_session

    route_path, embedder = corridor_route
    session = tmp_path / "walk"
    writer = SessionWriter(session, kind="navigate", route_file=str(route_path),
                           model_sha256=embedder.manifest_sha256, settings={"matcher": "online"})
    loop = RealtimeLoop(ImageFolderCamera(dataset("corridor", "query"), fps=10.0, paced=True),
                        _core(route_path, embedder), session=writer)
    loop.run(max_frames=15)
    writer.close()
    rows = (session / "positions.csv").read_text().splitlines()
    rows[5] = rows[5].split(",")[0] + ",99,0.5"
    (session / "positions.csv").write_text("\n".join(rows) + "\n")
    result = replay_cmd.compare(session, [], [
        [str(seq), "" if m is None or m.route_index is None else str(m.route_index),
         "" if m is None else repr(float(m.confidence))]
        for seq, m in replay_session(SessionCamera(session), _core(route_path, embedder)).positions])
    assert result["positions"]["identical"] is False and result["positions"]["first_difference"] == 4


def test_max_fps_caps_the_capture_rate(tmp_path):
    import cv2

    folder = tmp_path / "imgs"
    folder.mkdir()
    rng = np.random.default_rng(0)
    for i in range(200):
        cv2.imwrite(str(folder / f"{i:04d}.png"), rng.integers(0, 255, (24, 32, 3), dtype=np.uint8))

    class CountingCore:  # minimal stand-in: this test is about pacing, not navigation
        def start(self, t): return []
        def embed(self, frame): return np.zeros(4, np.uint8)
        def localize(self, frame, code):
            return type("S", (), {"cues": [], "match": None})()
        def finish(self, t): return []

    loop = RealtimeLoop(ImageFolderCamera(folder), CountingCore(), max_fps=10.0)
    timer = threading.Timer(0.55, loop.stop)
    timer.start()
    stats = loop.run()
    timer.cancel()
    assert 3 <= stats.captured <= 7  # ~10 per second for 0.55 s, not 200


def test_capture_failure_surfaces_as_the_original_error():
    from intoer_app.errors import CaptureError

    class DeadCamera:
        name = "dead"

        def open(self): pass

        def read(self):
            raise CaptureError("oak: camera lost and not back after 3 reconnect attempts")

        def close(self): pass

    class Core:
        def start(self, t): return []
        def finish(self, t): return []

    with pytest.raises(CaptureError, match="not back after 3"):
        RealtimeLoop(DeadCamera(), Core()).run()


def test_slow_matching_works_on_the_newest_frame_and_the_session_keeps_only_those(
        corridor_route, tmp_path):
    """A board whose matching is slower than its embedding (here: the real core with 80 ms
    added to every localize): an embedded frame waiting for the matcher is replaced by a
    newer one instead of queueing (issue 13: only the newest frame between stages), and
    the session holds exactly the frames that were localized, so it still replays to the
    same cues and positions."""
    from intoer_app.capture.frame import Frame
    from intoer_app.capture.replay import list_images, read_image
    from intoer_app.capture.session import SessionWriter

    route_path, embedder = corridor_route
    images = [read_image(p) for p in list_images(dataset("corridor", "query"))[:40]]

    class LiveFolder:  # the corridor images as a live camera at 25 frames/s
        name, live = "live-folder", True

        def __init__(self):
            self.n = 0

        def open(self): pass

        def read(self):
            if self.n >= len(images):
                return None
            time.sleep(0.04)
            self.n += 1
            return Frame(seq=self.n - 1, timestamp=time.monotonic(), image=images[self.n - 1])

        def close(self): pass

    core = _core(route_path, embedder)
    localize = core.localize

    def slow_localize(frame, code):
        time.sleep(0.08)
        return localize(frame, code)

    core.localize = slow_localize
    session = tmp_path / "walk"
    writer = SessionWriter(session, kind="navigate", route_file=str(route_path),
                           model_sha256=embedder.manifest_sha256, settings={"matcher": "online"})
    loop = RealtimeLoop(LiveFolder(), core, session=writer)
    stats = loop.run()
    writer.close()
    assert loop._matchslot.dropped > 0  # embedded frames replaced while matching ran
    assert stats.localized + stats.dropped == stats.captured == 40
    data = load_session(session)
    assert len(data.frames) == stats.localized == len(data.positions)
    p = argparse.ArgumentParser()
    replay_cmd.register(p.add_subparsers())
    args = p.parse_args(["replay", str(session), "--out", str(tmp_path / "again")])
    assert args.func(args) == 0
