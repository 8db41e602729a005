"""The CLI round trip a wearable makes: record, navigate live into a session, replay it."""

from __future__ import annotations

import json
import subprocess
import sys

from conftest import checkout_env, dataset


def intoer(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "intoer_app.cli", *args], capture_output=True,
                          text=True, timeout=600, env=checkout_env())


def test_navigate_session_replays_identically(tmp_path):
    corridor = dataset("corridor")
    route = tmp_path / "c.sqlite"
    rec = intoer("record", "--camera", f"folder:{corridor / 'ref'}", "--out", str(route),
                 "--session-out", str(tmp_path / "rec"))
    assert rec.returncode == 0, rec.stderr
    assert len(list((tmp_path / "rec" / "frames").iterdir())) == 111
    nav = intoer("navigate", "--route", str(route), "--camera", f"folder:{corridor / 'query'}",
                 "--paced", "--fps", "10", "--session-out", str(tmp_path / "nav"), "--audio", "none")
    assert nav.returncode == 0, nav.stderr
    stats = json.loads(nav.stdout.strip().splitlines()[-1])
    # paced at 10 fps like a live camera: stale frames may be dropped, never queued
    assert stats["localized"] == stats["captured"] - stats["dropped"] >= 30
    rep = intoer("replay", str(tmp_path / "nav"), "--out", str(tmp_path / "rep"))
    assert rep.returncode == 0, rep.stdout + rep.stderr
    result = json.loads(rep.stdout.strip().splitlines()[-1])
    assert result["compare"]["positions"]["identical"] and result["compare"]["cues"]["identical"]
    assert result["compare"]["positions"]["live"] == stats["localized"]
