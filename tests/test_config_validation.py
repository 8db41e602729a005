"""Bad settings are refused in one line, by the same declaration, from a file or a flag.

Issue 11 point 3: ``c = nan`` passed ``config check`` and then nothing ever localized, a
misspelled table was accepted, ``"no"`` read as true, 5.5 frames was accepted, and
``--fps 0`` / ``--c high`` / ``sample_rate = "cd"`` ended in tracebacks. Every input runs
through the real CLI entry point (in-process: a traceback would fail the test).
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import cv2
import numpy as np
import pytest

from intoer_app.cli import main
from intoer_app.config import load_settings
from intoer_app.config_tables import FLAGS, TABLES
from intoer_app.errors import ConfigError
from intoer_app.match.params import FlowParams
from intoer_app.speak.settings import AudioSettings

ROOT = Path(__file__).resolve().parents[1]

# (file name, TOML text, words the one error line must contain): the inputs first.
BAD_FILES = [
    ("nan", "[match]\nc = nan\n", ["[match] c", "nan"]),
    ("polcy", '[polcy]\nverbosity = "quiet"\n', ["unknown table [polcy]", "did you mean [policy]?"]),
    ("camera_key", "[camera]\nexposure = 3\n", ["[camera]", "exposure", "unknown key"]),
    # a renamed key names its new name, not the nearest one (path_min_confidence)
    ("renamed_key", "[policy]\nmin_confidence = 0.5\n",
     ["[policy] min_confidence", "renamed position_confidence"]),
    ("speech_no", '[audio]\nspeech = "no"\n', ["[audio] speech", "true or false"]),
    ("fill_gaps_no", '[match]\nfill_gaps = "no"\n', ["[match] fill_gaps", "true or false"]),
    ("frames_fraction", "[policy]\noff_route_frames = 5.5\n", ["[policy] off_route_frames", "whole number"]),
    ("sample_rate_cd", '[audio]\nsample_rate = "cd"\n', ["[audio] sample_rate", "whole number"]),
    ("window_inf", "[match]\nwindow = inf\n", ["[match] window", "inf"]),
    ("camera_fps_0", "[camera]\nfps = 0\n", ["[camera] fps", "0"]),
    # Values the old check let through to the parts that use them.
    ("max_fps_text", '[realtime]\nmax_fps = "8"\n', ["[realtime] max_fps", "number"]),
    ("baud", "[gnss]\nbaudrate = 1234\n", ["[gnss] baudrate", "9600"]),
    ("labels_text", '[buttons]\nlabels = "door"\n', ["[buttons] labels", "list"]),
    ("buttons_source", '[buttons]\nsource = "gpio:x"\n', ["[buttons] source", "gpio:PIN"]),
    ("volume_bool", "[audio]\nvolume = true\n", ["[audio] volume", "[0, 1]"]),
    ("paces", "[match]\nk_plus_1 = 2\n", ["[match] paces", "k_plus_1"]),
    ("not_a_table", "c = 1\n", ["must be a [table]"]),
    ("bad_toml", "[match\n", ["invalid TOML"]),
]

BAD_FLAGS = [
    (["--fps", "0"], "--fps 0"),
    (["--fps", "-1"], "--fps -1"),
    (["--c", "high"], "--c high"),
    (["--c", "nan"], "--c nan"),
    (["--k-plus-1", "2.5"], "--k-plus-1 2.5"),
    (["--window", "inf"], "--window inf"),
    (["--verbosity", "loud"], "--verbosity loud"),
    (["--max-fps", "-3"], "--max-fps -3"),
]


def _images(folder: Path, n: int = 8, seed: int = 0) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    base = cv2.resize(rng.integers(0, 255, size=(60, 100 + 8 * n, 3), dtype=np.uint8),
                      (320 + 30 * n, 240), interpolation=cv2.INTER_CUBIC)
    for i in range(n):
        assert cv2.imwrite(str(folder / f"{i:04d}.jpg"), base[:, i * 30: i * 30 + 320])
    return folder


@pytest.fixture(scope="module")
def walk(tmp_path_factory) -> tuple[Path, Path]:
    """A real route file and an image folder to walk it with."""
    tmp = tmp_path_factory.mktemp("walk")
    frames = _images(tmp / "frames")
    route = tmp / "r.sqlite"
    assert main(["record", "--camera", f"folder:{frames}", "--out", str(route)]) == 0
    return route, frames


def _one_line_error(capsys, argv: list[str], *needles: str) -> str:
    rc = main(argv)
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2, err
    assert len(lines) == 1 and lines[0].startswith("intoer: error: "), err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


@pytest.mark.parametrize("name,text,needles", BAD_FILES, ids=[b[0] for b in BAD_FILES])
def test_bad_file_is_one_line_from_check_and_navigate(tmp_path, capsys, walk, name, text, needles):
    """``config check`` and ``navigate`` load the same way: the same line, naming the file."""
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    checked = _one_line_error(capsys, ["config", "check", str(path)], str(path), *needles)
    route, frames = walk
    navigated = _one_line_error(capsys, ["navigate", "--route", str(route), "--camera", f"folder:{frames}",
                                         "--audio", "none", "--config", str(path)], str(path))
    assert navigated == checked


@pytest.mark.parametrize("flag,named", BAD_FLAGS, ids=[f[1] for f in BAD_FLAGS])
def test_bad_flag_is_one_line(capsys, walk, flag, named):
    route, frames = walk
    _one_line_error(capsys, ["navigate", "--route", str(route), "--camera", f"folder:{frames}",
                             "--audio", "none", *flag], named)


def test_record_refuses_negative_fps_before_writing(tmp_path, capsys, walk):
    _, frames = walk
    out = tmp_path / "r.sqlite"
    _one_line_error(capsys, ["record", "--camera", f"folder:{frames}", "--out", str(out), "--fps", "-1"],
                    "--fps -1")
    assert not out.exists()


def test_good_flags_and_file_reach_the_parts(tmp_path, capsys, walk):
    """A flag overrides its key; a store_true flag left off keeps the file's true."""
    cfg = tmp_path / "c.toml"
    cfg.write_text("[camera]\npaced = true\nfps = 5\n[match]\nc = 1\n")
    from intoer_app.commands.common import camera_options, match_params, settings_table
    from intoer_app.cli import build_parser
    args = build_parser().parse_args(["navigate", "--route", "r", "--camera", "folder:x", "--config", str(cfg),
                                      "--fps", "20", "--window", "7"])
    table = settings_table(args)
    assert camera_options(args, table) == {"width": 640, "height": 480, "fps": 20.0, "paced": True}
    params = match_params(args, table)
    assert (params.c, params.window) == (1.0, 7) and isinstance(params.window, int)
    route, frames = walk
    assert main(["navigate", "--route", str(route), "--camera", f"folder:{frames}", "--audio", "none",
                 "--quiet-stdout", "--fps", "2", "--c", "0.9", "--config", str(cfg)]) == 0


def test_defaults_pass_check_and_read_back_as_the_defaults(tmp_path, capsys):
    assert main(["config", "defaults"]) == 0
    text = capsys.readouterr().out
    path = tmp_path / "defaults.toml"
    path.write_text(text)
    assert main(["config", "check", str(path)]) == 0
    assert capsys.readouterr().out.strip() == f"{path}: ok"
    tables = load_settings(path, TABLES)
    assert set(tomllib.loads(text)) == set(TABLES)
    for name, table in TABLES.items():
        assert table.cls(**tables[name]) == table.cls(), name
    # One description and range per setting, right above it.
    lines = text.splitlines()
    for name, table in TABLES.items():
        start = lines.index(f"[{name}]")
        for d in table.settings():
            key = next(i for i, ln in enumerate(lines) if i > start and (
                ln.startswith(f"{d.name} = ") or ln == f"# {d.name} = (unset)"))
            assert lines[key - 1].startswith(f"# {d.spec.doc} ("), (name, d.name)


def test_every_setting_is_declared():
    """A field added without ``setting(...)`` (or a declaration in config_tables) fails here."""
    for name, table in TABLES.items():
        for d in table.settings():
            assert d.spec.doc != "(undocumented)", f"[{name}] {d.name}"
            assert d.kind.base in (bool, int, float, str), f"[{name}] {d.name}: not a TOML type"
            if d.kind.base in (int, float) and not d.kind.seq:
                assert d.spec.lo is not None or d.spec.choices, f"[{name}] {d.name} has no range"
    for flag in FLAGS:
        assert TABLES[flag.table].get(flag.key) is not None, flag


def test_byte_order_mark_is_not_an_error(tmp_path, capsys):
    path = tmp_path / "bom.toml"
    path.write_bytes("\ufeff[policy]\nverbosity = \"quiet\"\n".encode())
    assert main(["config", "check", str(path)]) == 0
    assert load_settings(path, TABLES) == {"policy": {"verbosity": "quiet"}}


def test_deploy_config_passes_check(capsys):
    assert main(["config", "check", str(ROOT / "deploy" / "config.toml")]) == 0


def test_parts_built_in_code_are_held_to_the_declaration():
    with pytest.raises(ConfigError, match="c = nan"):
        FlowParams(c=math.nan)
    with pytest.raises(ConfigError, match="window"):
        FlowParams(window=2.5)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="speech"):
        AudioSettings(speech="no")  # type: ignore[arg-type]
    # Replayed sessions store settings as JSON (paces a list): still accepted.
    stored = dataclasses.asdict(FlowParams())
    stored["paces"] = list(stored["paces"])
    assert FlowParams(**stored).paces == tuple(FlowParams().paces)
