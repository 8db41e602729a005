"""Deployment files: the install script parses and installs the OAK udev rule, the
systemd unit is valid, and the example config is accepted by every settings class."""

from __future__ import annotations

import configparser
import re
import shlex
import shutil
import subprocess
import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DEPLOY = REPO / "deploy"


def test_install_script_is_valid_bash_and_installs_udev_rule():
    script = DEPLOY / "install.sh"
    subprocess.run(["bash", "-n", str(script)], check=True)
    text = script.read_text()
    # the rule itself (intoer group only) is checked in tests/test_faults_privacy.py
    assert '"$SRC/deploy/80-movidius.rules" /etc/udev/rules.d/80-movidius.rules' in text
    for needed in ("espeak-ng", "alsa-utils", "python3-venv", "/opt/intoer", "useradd --system",
                   "/etc/intoer/config.toml" if "/etc/intoer/config.toml" in text else "$ETC/config.toml"):
        assert needed in text, needed


def _unit() -> configparser.RawConfigParser:
    parser = configparser.RawConfigParser(strict=False, interpolation=None)
    parser.optionxform = str  # systemd keys are case-sensitive
    parser.read(DEPLOY / "intoer.service")
    return parser


def test_unit_file_parses_and_starts_navigation_with_restart():
    unit = _unit()
    assert set(unit.sections()) == {"Unit", "Service", "Install"}
    svc = unit["Service"]
    assert svc["Restart"] == "on-failure" and svc["User"] == "intoer"
    assert svc["NoNewPrivileges"] == "yes" and svc["ProtectSystem"] == "strict"
    argv = shlex.split(svc["ExecStart"])
    assert argv[0] == "/opt/intoer/venv/bin/intoer" and argv[1] == "navigate"
    assert argv[argv.index("--camera") + 1] in ("oak", "${INTOER_CAMERA}")
    assert argv[argv.index("--config") + 1] == "/etc/intoer/config.toml"
    assert unit["Install"]["WantedBy"] == "multi-user.target"


def test_unit_exec_start_is_accepted_by_the_cli():
    try:
        from intoer_app.cli import build_parser
        parser = build_parser()
    except ImportError as exc:
        pytest.skip(f"CLI not importable yet: {exc}")
    argv = shlex.split(_unit()["Service"]["ExecStart"])[1:]
    argv = [a.replace("${INTOER_CAMERA}", "oak") for a in argv if a != "$INTOER_EXTRA_ARGS"]
    args = parser.parse_args(argv)
    assert args.command == "navigate" and str(args.config) == "/etc/intoer/config.toml"


@pytest.mark.skipif(shutil.which("systemd-analyze") is None, reason="systemd-analyze not installed")
def test_systemd_analyze_verify(tmp_path):
    unit = tmp_path / "intoer.service"
    shutil.copy(DEPLOY / "intoer.service", unit)
    res = subprocess.run(["systemd-analyze", "verify", str(unit)], capture_output=True, text=True)
    problems = [line for line in (res.stdout + res.stderr).splitlines() if line.strip()
                # the venv exists only on the board; everything else must be clean
                and not re.search(r"Command /opt/intoer/venv/bin/intoer is not executable", line)]
    assert problems == []


def test_example_config_is_accepted_by_every_settings_class():
    from intoer_app.config import build, load_toml
    from intoer_app.gnss.reader import GnssSettings
    from intoer_app.inputs.sources import ButtonSettings
    from intoer_app.match.params import FlowParams
    from intoer_app.nav.policy import PolicySettings
    from intoer_app.nav.realtime import RealtimeSettings

    path = DEPLOY / "config.toml"
    tomllib.loads(path.read_text())
    table = load_toml(path)
    classes = {"match": FlowParams, "policy": PolicySettings, "realtime": RealtimeSettings,
               "gnss": GnssSettings, "buttons": ButtonSettings}
    try:
        from intoer_app.speak.engine import AudioSettings
        classes["audio"] = AudioSettings
    except ImportError:
        pass
    for section, cls in classes.items():
        build(cls, section, table, source=str(path))
    assert set(table["camera"]) <= {"width", "height", "fps", "paced", "spec"}
    assert build(ButtonSettings, "buttons", table).source == "gpio:17"
    assert set(table) <= set(classes) | {"camera", "audio"}


def test_deploy_config_runs_the_measured_matcher_and_policy():
    """The board's config may choose hardware, voice and rates, but the matcher and the
    cue policy it sets must be the defaults the docs' figures were measured with: a
    value left over from an earlier design (``window = 10`` once meant a 10-frame
    sliding window; it now sets how long the entry prior lasts) would make the device
    run something no benchmark measured."""
    from intoer_app.config import build, load_toml
    from intoer_app.match.params import FlowParams
    from intoer_app.nav.policy import PolicySettings

    path = DEPLOY / "config.toml"
    table = load_toml(path)
    for section, cls in {"match": FlowParams, "policy": PolicySettings}.items():
        built, default = build(cls, section, table, source=str(path)), cls()
        changed = {k: getattr(built, k) for k in table.get(section, {}) if getattr(built, k) != getattr(default, k)}
        assert not changed, f"{path} [{section}] moves measured defaults: {changed}"
