"""What the CLI says must not mislead: a missing camera library is named as such (on
screen and aloud), a mistyped flag shows its own command's usage, and a model rebuild
does not overwrite the shipped model by default."""

from __future__ import annotations

import argparse
import importlib.util
import json
from pathlib import Path

import pytest

from intoer_app.commands import devices
from intoer_app.commands import model as model_cmd
from intoer_app.embed.manifest import MANIFEST_NAME, shipped_model_dir
from test_cli_errors import _images, _one_line_error, intoer
from test_live_fakes import FakeDai, FakeRs

no_realsense = pytest.mark.skipif(importlib.util.find_spec("pyrealsense2") is not None,
                                  reason="pyrealsense2 is installed here")


@no_realsense
def test_devices_says_the_realsense_library_is_missing_not_none_found():
    proc = intoer("devices")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    rs = lines[lines.index("RealSense cameras (pyrealsense2):") + 1]
    assert rs == "  library not installed: pip install 'intoer_app[realsense]'"
    # the camera library's own console warnings (depthai: "USB protocol not available -
    # If running in a container ...") are not printed
    assert "[depthai]" not in proc.stderr and "warning" not in proc.stderr.lower()
    found = json.loads(intoer("devices", "--json").stdout)
    assert found["realsense"] == [] and "not installed" in found["problems"]["realsense"]


def test_devices_explains_an_absent_usb_bus_and_stays_quiet_with_libraries(tmp_path):
    said = devices.problems(usb_bus=tmp_path / "no_bus")
    if importlib.util.find_spec("depthai") is not None:
        assert said["oak"] == f"none found: no USB bus visible here ({tmp_path / 'no_bus'} is absent)"
    else:
        assert said["oak"] == "library not installed: pip install 'intoer_app[oak]'"
    text = devices.render({"oak": [], "realsense": [], "video": [], "serial": [], "problems": said})
    assert said["oak"] in text
    # libraries present (fakes of the SDKs) and a USB bus: the plain "none found"
    found = devices.collect(dai_module=FakeDai(devices=[]), rs_module=FakeRs(), usb_bus=tmp_path)
    assert found["problems"] == {}
    lines = devices.render(found).splitlines()
    assert lines[lines.index("OAK cameras (depthai):") + 1] == "  none found"


@no_realsense
def test_realsense_camera_without_its_library_is_said_aloud_as_missing_software(tmp_path):
    db = _images(tmp_path / "db", n=12)
    route = tmp_path / "r.sqlite"
    assert intoer("record", "--camera", f"folder:{db}", "--out", str(route)).returncode == 0
    out = tmp_path / "audio"
    proc = intoer("navigate", "--route", str(route), "--camera", "realsense",
                  "--audio", "wav", "--wav-out", str(out))
    _one_line_error(proc, "pip install 'intoer_app[realsense]'")
    timeline = (out / "timeline.csv").read_text()
    assert "Camera software is not installed" in timeline
    assert "Check the cable" not in timeline


def test_mistyped_flag_shows_the_subcommands_usage():
    proc = intoer("navigate", "--route", "r.sqlite", "--camera", "webcam", "--wav-ot", "x")
    assert proc.returncode == 2
    assert proc.stderr.startswith("usage: intoer navigate ")
    assert proc.stderr.strip().splitlines()[-1] == "intoer navigate: error: unrecognized arguments: --wav-ot x"
    proc = intoer("navigate", "--rout", "x")
    assert proc.returncode == 2 and proc.stderr.startswith("usage: intoer navigate ")
    proc = intoer("model", "info", "--modeldir", "m")
    assert proc.stderr.startswith("usage: intoer model info ")
    assert "unrecognized arguments: --modeldir m" in proc.stderr


def _parse(argv):
    parser = argparse.ArgumentParser(prog="intoer")
    model_cmd.register(parser.add_subparsers(dest="command", required=True))
    return parser.parse_args(argv)


def test_model_build_without_out_does_not_target_the_shipped_model(tmp_path):
    args = _parse(["model", "build"])
    assert args.out is not None
    assert (tmp_path / args.out).resolve() != shipped_model_dir().resolve()
    assert Path(args.out).resolve() != shipped_model_dir().resolve()
    # where the build writes is not part of the model: a rebuild into another folder
    # stores the shipped manifest's own command
    shipped = json.loads((shipped_model_dir() / MANIFEST_NAME).read_text())
    assert model_cmd._command_line(_parse(["model", "build", "--out", str(tmp_path)])) == shipped["build"]["command"]
