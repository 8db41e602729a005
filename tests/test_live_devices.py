"""`intoer devices` with no hardware (prints "none found") and with fake SDK devices."""

from __future__ import annotations

import argparse
import json

from intoer_app.commands import devices
from test_live_fakes import FakeDai, FakeRs


def test_render_with_nothing_attached_says_none_found():
    text = devices.render({"oak": [], "realsense": [], "video": [], "serial": []})
    assert text.count("none found") == 4 and "OAK cameras" in text


def test_collect_lists_fake_sdk_devices_with_camera_specs():
    found = devices.collect(dai_module=FakeDai(devices=["18443010A1B2C3D400"]), rs_module=FakeRs())
    assert found["oak"][0]["spec"] == "oak:18443010A1B2C3D400"
    assert found["realsense"][0]["spec"] == "realsense:123"
    assert all("spec" in d for d in found["video"] + found["serial"])
    text = devices.render(found)
    assert "oak:18443010A1B2C3D400" in text and "D435" in text


def test_video_devices_glob(tmp_path):
    (tmp_path / "video0").touch()
    (tmp_path / "video10").touch()
    (tmp_path / "video2").touch()
    got = devices.video_devices(str(tmp_path / "video*"))
    assert [d["spec"] for d in got] == ["webcam:0", "webcam:2", "webcam:10"]


def test_command_runs_on_this_machine(capsys):
    p = argparse.ArgumentParser()
    devices.register(p.add_subparsers())
    args = p.parse_args(["devices", "--json"])
    assert args.func(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"oak", "realsense", "video", "serial", "problems"}
