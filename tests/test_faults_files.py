"""Issue 11 point 5: a malformed route or session file gives ONE line naming the file and
the field, never a traceback; `route finish` refuses another model's route; a session
replays from any working folder and after being moved with its route. Real SQLite route
files recorded from Gardens Point frames with the real embedder, real session folders
written by `intoer navigate --session-out`, the real CLI."""

from __future__ import annotations

import json
import shutil
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from intoer_app.cli import main
from tests.conftest import REPO, dataset


def walk_folder(tmp: Path, n: int = 14) -> Path:
    folder = tmp / "walk"
    folder.mkdir(exist_ok=True)
    for p in sorted((dataset("gardens_point_walking") / "day_left").glob("*.jpg"))[:n]:
        if not (folder / p.name).exists():
            (folder / p.name).symlink_to(p)
    return folder


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A finished route and a navigate session over it, made with relative paths from
    their own folder (as a user types them)."""
    base = tmp_path_factory.mktemp("walks")
    walk_folder(base)
    run = lambda *a: subprocess.run([sys.executable, "-m", "intoer_app.cli", *a], cwd=base,
                                    capture_output=True, text=True, timeout=300,
                                    env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"})
    lm = base / "lm.txt"
    lm.write_text("4,door,main door\n")
    proc = run("record", "--camera", "folder:walk", "--out", "maps/r.sqlite", "--landmarks", "lm.txt")
    assert proc.returncode == 0, proc.stderr
    proc = run("navigate", "--route", "maps/r.sqlite", "--camera", "folder:walk",
               "--session-out", "sessions/s1", "--audio", "none")
    assert proc.returncode == 0, proc.stderr
    return base


def one_line(capsys, argv: list[str], *needles: str) -> str:
    """Run the CLI in-process; exactly one error line, holding every needle."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.startswith("intoer: error:")]
    assert len(lines) == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


def damaged_route(recorded, tmp_path, *sql: str) -> Path:
    path = tmp_path / "damaged.sqlite"
    shutil.copy(recorded / "maps" / "r.sqlite", path)
    db = sqlite3.connect(path)
    for statement in sql:
        db.execute(statement)
    db.commit()
    db.close()
    return path


def content(path: Path) -> list[str]:
    db = sqlite3.connect(path)
    try:
        return list(db.iterdump())
    finally:
        db.close()


ROUTE_FAULTS = {
    "dim not a number": (["UPDATE meta SET value='sixty' WHERE key='dim'"], "meta 'dim' is 'sixty'"),
    "dim missing": (["DELETE FROM meta WHERE key='dim'"], "meta 'dim' is missing"),
    "dim zero": (["UPDATE meta SET value='0' WHERE key='dim'"], "meta 'dim' is '0'"),
    "extra not JSON": (["UPDATE meta SET value='{frame_spacing' WHERE key='extra'"], "meta 'extra' is not JSON"),
    "extra a list": (["UPDATE meta SET value='[1]' WHERE key='extra'"], "meta 'extra' is list"),
    "timestamp soon": (["UPDATE frames SET timestamp='soon' WHERE idx=3"],
                       "frames.timestamp of frame 3 is 'soon'"),
    "no model": (["DELETE FROM meta WHERE key='manifest_sha256'"], "meta 'manifest_sha256' is missing"),
    "landmark index text": (["UPDATE landmarks SET frame_index='four'"], "landmarks.frame_index 'four'"),
    "landmark index past end": (["UPDATE landmarks SET frame_index=99999"], "landmarks.frame_index 99999"),
    "descriptor text": (["UPDATE frames SET descriptor='abc' WHERE idx=2"], "frames.descriptor of frame 2"),
    "stats cut": (["UPDATE stats SET value=substr(value, 1, 10) WHERE name='std'"], "stats 'std'"),
}


@pytest.mark.parametrize("kind", sorted(ROUTE_FAULTS))
def test_malformed_route_file_is_one_line(recorded, tmp_path, capsys, kind):
    sql, needle = ROUTE_FAULTS[kind]
    path = damaged_route(recorded, tmp_path, *sql)
    before = content(path)
    one_line(capsys, ["navigate", "--route", str(path), "--camera", str(recorded / "walk"),
                      "--audio", "none"], str(path), needle)
    if kind not in ("dim zero", "dim missing", "dim not a number", "descriptor text", "stats cut",
                    "extra not JSON", "extra a list"):
        one_line(capsys, ["route", "info", str(path)], str(path), needle)
    assert content(path) == before  # nothing recorded is touched


def test_malformed_stored_fix_is_dropped_not_fatal(recorded, tmp_path):
    from intoer_app.route.store import load_route
    path = damaged_route(recorded, tmp_path, "UPDATE frames SET lat='north', lon=11.5 WHERE idx=1",
                         "UPDATE frames SET lat=48.1, lon=11.5, hdop='x' WHERE idx=2")
    route = load_route(path)
    assert route.gnss[1] is None and route.gnss[2] is None and len(route) == 14


def test_a_stored_index_with_a_damaged_value_is_computed_again(recorded, tmp_path):
    from intoer_app.route.store import load_route
    assert load_route(recorded / "maps" / "r.sqlite").index is not None
    for blob in ("index_proj", "index_axes", "index_norm"):
        path = damaged_route(recorded, tmp_path)
        db = sqlite3.connect(path)
        (value,) = db.execute("SELECT value FROM stats WHERE name=?", (blob,)).fetchone()
        nan = np.float32(np.nan).tobytes()  # one value of the blob turned to NaN: same length
        db.execute("UPDATE stats SET value=? WHERE name=?", (nan + bytes(value)[4:], blob))
        db.commit()
        db.close()
        assert load_route(path).index is None, blob  # the matcher computes it from the codes


def test_route_finish_refuses_another_models_route(recorded, tmp_path, capsys):
    path = damaged_route(recorded, tmp_path, "UPDATE meta SET value='" + "0" * 64 +
                         "' WHERE key='manifest_sha256'", "UPDATE meta SET value='0' WHERE key='complete'")
    before = content(path)
    one_line(capsys, ["route", "finish", str(path)], str(path), "another model")
    assert content(path) == before


def session_copy(recorded, tmp_path) -> Path:
    dst = tmp_path / "s"
    shutil.copytree(recorded / "sessions" / "s1", dst, symlinks=True)
    return dst


def _edit_manifest(session: Path, fn) -> None:
    m = session / "manifest.json"
    m.write_text(json.dumps(fn(json.loads(m.read_text()))))


def _edit_csv(session: Path, name: str, line: int, old: str, new: str) -> None:
    p = session / name
    rows = p.read_text().split("\n")
    assert old in rows[line - 1], rows[line - 1]
    rows[line - 1] = rows[line - 1].replace(old, new, 1)
    p.write_text("\n".join(rows))


def _set_match(m):
    m["settings"]["match"]["windw"] = 10
    return m


def _list(m):
    return [m]


def _policy_not_object(m):
    m["settings"]["policy"] = "detailed"
    return m


def _settings_list(m):
    m["settings"] = [1, 2]
    return m


def _route_gone(m):
    m["route_file"], m["route_file_relative"] = "/nowhere/r.sqlite", "../nowhere/r.sqlite"
    return m


def _spacing_text(m):
    m["settings"]["frame_spacing_m"] = "two"
    return m


MANIFEST_FAULTS = {
    "manifest a list": (_list, "manifest.json: is a JSON list"),
    "unknown stored setting": (_set_match, "unknown key(s) in [match]: windw"),
    "policy not an object": (_policy_not_object, "settings.policy is not an object"),
    "settings a list": (_settings_list, "field 'settings' is list"),
    "route gone": (_route_gone, "route_file '/nowhere/r.sqlite' not found"),
    "spacing text": (_spacing_text, "settings.frame_spacing_m is 'two'"),
}


@pytest.mark.parametrize("kind", sorted(MANIFEST_FAULTS))
def test_malformed_session_manifest_is_one_line(recorded, tmp_path, capsys, kind):
    fn, needle = MANIFEST_FAULTS[kind]
    session = session_copy(recorded, tmp_path)
    _edit_manifest(session, fn)
    one_line(capsys, ["replay", str(session)], "manifest.json", needle)


def _first_data_line(session: Path, name: str) -> tuple[int, str]:
    lines = (session / name).read_text().split("\n")
    return 2, lines[1]


def test_bad_numbers_in_session_csvs_name_file_line_and_field(recorded, tmp_path, capsys):
    session = session_copy(recorded, tmp_path)
    row = (session / "frames.csv").read_text().split("\n")[1]
    _edit_csv(session, "frames.csv", 2, row.split(",")[1], "soon")
    one_line(capsys, ["replay", str(session)], "frames.csv:2: field 'timestamp' is 'soon'")

    session = session_copy(recorded, tmp_path / "b")
    (session / "events.csv").write_text("time,frame,kind,value\n1.5,x,button,repeat\n")
    one_line(capsys, ["replay", str(session)], "events.csv:2: field 'frame' is 'x'")

    session = session_copy(recorded, tmp_path / "c")
    (session / "events.csv").write_text("time,frame,kind,value\nlater,3,button,repeat\n")
    one_line(capsys, ["replay", str(session)], "events.csv:2: field 'time' is 'later'")

    session = session_copy(recorded, tmp_path / "d")
    row = (session / "positions.csv").read_text().split("\n")[1]
    (session / "positions.csv").write_text(f"frame,route_index,confidence\n{row.split(',')[0]},five,0.5\n")
    one_line(capsys, ["replay", str(session)], "positions.csv:2: field 'route_index' is 'five'")

    session = session_copy(recorded, tmp_path / "e")
    (session / "positions.csv").write_text("frame,route_index,confidence\n0,3,high\n")
    one_line(capsys, ["replay", str(session)], "positions.csv:2: field 'confidence' is 'high'")


def test_non_utf8_session_csv_is_one_line(recorded, tmp_path, capsys):
    session = session_copy(recorded, tmp_path)
    with (session / "cues.csv").open("ab") as fh:
        fh.write("0.5,3,info,caf\xe9,1\n".encode("latin-1"))
    one_line(capsys, ["replay", str(session)], "cues.csv: not UTF-8")


def test_session_path_that_is_a_file(tmp_path, capsys):
    f = tmp_path / "walk.session"
    f.write_text("not a folder")
    one_line(capsys, ["replay", str(f)], str(f), "is a file, not a session folder")


def test_session_replays_from_another_folder_and_after_moving(recorded, tmp_path):
    """The route was typed as maps/r.sqlite in the session's parent folder."""
    m = json.loads((recorded / "sessions" / "s1" / "manifest.json").read_text())
    assert Path(m["route_file"]).is_absolute() and m["route_file_relative"] == "../../maps/r.sqlite"
    replay = lambda session, cwd: subprocess.run(
        [sys.executable, "-m", "intoer_app.cli", "replay", str(session)], cwd=cwd,
        capture_output=True, text=True, timeout=300, env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"})
    proc = replay(recorded / "sessions" / "s1", tmp_path)  # another working folder
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["compare"]["cues"]["identical"]
    # sessions and maps moved together to another place; the old route is gone
    moved = tmp_path / "moved"
    shutil.copytree(recorded / "sessions", moved / "sessions", symlinks=True)
    shutil.copytree(recorded / "maps", moved / "maps")
    _edit_manifest(moved / "sessions" / "s1",
                   lambda m: {**m, "route_file": str(tmp_path / "gone" / "r.sqlite")})
    proc = replay(moved / "sessions" / "s1", tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["compare"]["positions"]["identical"]
