"""Issue 11 point 7: what the device records is the wearer's alone, and the service runs
with the seccomp filters of its unit.

- Route files (and SQLite's -wal/-shm), session folders and files, cue WAVs and their
  timelines are created 0600/0700 under umask 0000 and 0022 (real SQLite, real files).
- The udev rule gives the OAK camera to the ``intoer`` group only.
- ``deploy/intoer.service``'s MemoryDenyWriteExecute= and SystemCallFilter=@system-service
  are installed here with libseccomp as systemd 252 builds them (the syscall list read
  from ``systemd-analyze syscall-filter``, any other call failing with EPERM), and
  the real pipeline runs under them: onnxruntime embedding, OpenCV decoding, numpy,
  SQLite in WAL mode, and speech through the pyttsx3 worker process to a WAV.
"""

from __future__ import annotations

import configparser
import contextlib
import ctypes
import ctypes.util
import json
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
DEPLOY = REPO / "deploy"


def mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


@contextlib.contextmanager
def umask(value: int):
    old = os.umask(value)
    try:
        yield
    finally:
        os.umask(old)


@pytest.mark.parametrize("mask", [0o000, 0o022])
def test_route_file_wal_and_shm_are_owner_only(tmp_path, mask):
    from intoer_app.capture.frame import GnssFix
    from intoer_app.route.store import RouteWriter, load_route

    path = tmp_path / "maps" / "home.sqlite"
    with umask(mask):
        w = RouteWriter(path, manifest_sha256="a" * 64, dim=8, commit_interval_s=0.0)
        for i in range(3):
            w.add_frame(float(i), np.full(8, i, np.uint8), b"thumb",
                        GnssFix(48.1 + i * 1e-5, 11.5, 1, 8, 0.9))
        wal, shm = Path(f"{path}-wal"), Path(f"{path}-shm")
        assert wal.exists() and shm.exists()  # open, mid-recording
        assert (mode(path), mode(wal), mode(shm)) == (0o600, 0o600, 0o600)
        assert mode(path.parent) == 0o700
        w.finish(lambda c: c.astype(np.float32))
    assert mode(path) == 0o600 and len(load_route(path)) == 3


@pytest.mark.parametrize("mask", [0o000, 0o022])
def test_session_folder_and_files_are_owner_only(tmp_path, mask):
    from intoer_app.capture.frame import Frame
    from intoer_app.capture.session import SessionWriter
    from intoer_app.speak.cue import Cue, CueKind

    folder = tmp_path / "sessions" / "walk1"
    rng = np.random.default_rng(0)
    with umask(mask):
        with SessionWriter(folder, kind="navigate", route_file="r.sqlite") as w:
            w.write_frame(Frame(0, 0.0, rng.integers(0, 255, (32, 32, 3), np.uint8)))
            w.cue(Cue(CueKind.INFO, "hello", time=0.0))
            w.position(0, None)
    made = [folder.parent, folder, *folder.rglob("*")]
    assert {p.name: mode(p) for p in made if p.is_dir()} == \
        {"sessions": 0o700, "walk1": 0o700, "frames": 0o700}
    files = {p.name: mode(p) for p in made if p.is_file()}
    assert set(files) >= {"manifest.json", "frames.csv", "events.csv", "cues.csv",
                          "positions.csv", "000000.jpg"}
    assert set(files.values()) == {0o600}, files


def test_cue_wav_and_timeline_are_owner_only(tmp_path):
    from intoer_app.speak.earcons import make_all
    from intoer_app.speak.sinks import WavTimelineSink

    with umask(0o022):
        sink = WavTimelineSink.in_dir(tmp_path / "audio")
        sink.play(next(iter(make_all(22050).values())), 0.0)
        sink.close()
    assert mode(tmp_path / "audio") == 0o700
    assert mode(tmp_path / "audio" / "cues.wav") == 0o600
    assert mode(tmp_path / "audio" / "timeline.csv") == 0o600


def test_udev_rule_gives_the_camera_to_the_intoer_group_only():
    rule = (DEPLOY / "80-movidius.rules").read_text()
    lines = [ln for ln in rule.splitlines() if ln.strip() and not ln.startswith("#")]
    assert lines == ['SUBSYSTEM=="usb", ATTRS{idVendor}=="03e7", MODE="0660", GROUP="intoer"']
    install = (DEPLOY / "install.sh").read_text()
    assert "0666" not in install and "deploy/80-movidius.rules" in install


def _unit() -> configparser.SectionProxy:
    parser = configparser.RawConfigParser(strict=False, interpolation=None)
    parser.optionxform = str
    parser.read(DEPLOY / "intoer.service")
    return parser["Service"]


def test_unit_is_hardened():
    svc = _unit()
    assert svc["CapabilityBoundingSet"] == "" and svc["AmbientCapabilities"] == ""
    assert "SystemCallFilter=@system-service" in (DEPLOY / "intoer.service").read_text()
    assert "getuid" in unit_syscalls() and "mount" not in unit_syscalls()
    assert svc["MemoryDenyWriteExecute"] == "yes" and svc["UMask"] == "0077"
    for key in ("NoNewPrivileges", "PrivateTmp", "ProtectHome", "RestrictRealtime",
                "ProtectKernelTunables", "LockPersonality", "RemoveIPC"):
        assert svc[key] == "yes", key
    assert svc["ProtectSystem"] == "strict" and "/var/lib/intoer" in svc["ReadWritePaths"]


# --- the unit's seccomp filters, built as systemd builds them -------------------------

SCMP_ACT_ALLOW = 0x7FFF0000
SCMP_CMP_MASKED_EQ = 7
PROT_WRITE, PROT_EXEC, SHM_EXEC = 0x2, 0x4, 0o100000


def scmp_act_errno(e: int) -> int:
    return 0x00050000 | (e & 0xFFFF)


class ArgCmp(ctypes.Structure):
    _fields_ = [("arg", ctypes.c_uint), ("op", ctypes.c_int),
                ("datum_a", ctypes.c_uint64), ("datum_b", ctypes.c_uint64)]


def syscall_groups() -> dict[str, list[str]]:
    """``systemd-analyze syscall-filter``: every @group and its members."""
    out = subprocess.run(["systemd-analyze", "syscall-filter"], capture_output=True, text=True,
                         check=True).stdout
    groups, name = {}, None
    for line in out.splitlines():
        if line.startswith("@"):
            name = line.strip()
            groups[name] = []
        elif name and line.strip() and not line.strip().startswith("#"):
            groups[name].append(line.strip())
    return groups


def expand(group: str, groups: dict[str, list[str]]) -> set[str]:
    out = set()
    for item in groups[group]:
        out |= expand(item, groups) if item.startswith("@") else {item}
    return out


def unit_syscalls() -> set[str]:
    """The unit's SystemCallFilter= lines as systemd reads them: the first allow-list,
    then each ``~`` line removing its calls."""
    lines = [ln.split("=", 1)[1].strip() for ln in (DEPLOY / "intoer.service").read_text().splitlines()
             if ln.startswith("SystemCallFilter=")]
    groups = syscall_groups()

    def calls(items: str) -> set[str]:
        return set().union(*(expand(i, groups) if i.startswith("@") else {i} for i in items.split()))
    allowed = calls(lines[0])
    for ln in lines[1:]:
        allowed = allowed - calls(ln[1:]) if ln.startswith("~") else allowed | calls(ln)
    return allowed


def install_unit_filters() -> None:
    """MemoryDenyWriteExecute=yes (systemd's seccomp_memory_deny_write_execute) and the
    unit's SystemCallFilter= with its SystemCallErrorNumber=EPERM (the walk's results
    are checked, so a call that fails softly and matters still fails the test)."""
    lib = ctypes.CDLL(ctypes.util.find_library("seccomp") or "libseccomp.so.2", use_errno=True)
    lib.seccomp_init.restype = ctypes.c_void_p
    lib.seccomp_init.argtypes = [ctypes.c_uint32]
    lib.seccomp_syscall_resolve_name.argtypes = [ctypes.c_char_p]
    lib.seccomp_rule_add_array.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.c_int,
                                           ctypes.c_uint, ctypes.POINTER(ArgCmp)]
    lib.seccomp_load.argtypes = [ctypes.c_void_p]
    eperm = scmp_act_errno(1)

    mdwe = lib.seccomp_init(SCMP_ACT_ALLOW)
    for call, mask in (("mmap", PROT_WRITE | PROT_EXEC), ("mprotect", PROT_EXEC),
                       ("pkey_mprotect", PROT_EXEC), ("shmat", SHM_EXEC)):
        nr = lib.seccomp_syscall_resolve_name(call.encode())
        cmp = (ArgCmp * 1)(ArgCmp(2, SCMP_CMP_MASKED_EQ, mask, mask))
        assert lib.seccomp_rule_add_array(mdwe, eperm, nr, 1, cmp) == 0, call
    assert lib.seccomp_load(mdwe) == 0

    allow = lib.seccomp_init(eperm)
    for call in sorted(unit_syscalls()):
        nr = lib.seccomp_syscall_resolve_name(call.encode())
        if nr >= 0:  # names of other architectures resolve to negative numbers
            assert lib.seccomp_rule_add_array(allow, SCMP_ACT_ALLOW, nr, 0, None) == 0, call
    assert lib.seccomp_load(allow) == 0


def sandboxed_walk(out: Path) -> dict:
    """The service's work, inside the filters: embed real frames with onnxruntime, record
    and load a route, navigate it, speak the cues to a WAV through the TTS worker."""
    install_unit_filters()
    libc = ctypes.CDLL(None, use_errno=True)
    ok = libc.mmap(None, 4096, PROT_WRITE | PROT_EXEC, 0x22, -1, 0)
    fsuid = libc.setfsuid(os.getuid())  # harmless, and in @privileged: refused
    from intoer_app.capture.camera import frames, open_camera
    from intoer_app.embed.embedder import Embedder
    from intoer_app.nav.assemble import build_pipeline
    from intoer_app.nav.walk import run_walk
    from intoer_app.route.recorder import record_route
    from intoer_app.speak.engine import render_to_wav
    from tests.conftest import DATASETS

    src = DATASETS / "gardens_point_walking" / "day_left"
    folder = out / "walk"
    folder.mkdir()
    for p in sorted(src.glob("*.jpg"))[:12]:
        (folder / p.name).symlink_to(p)
    embedder = Embedder()
    record_route(frames(open_camera(f"folder:{folder}")), embedder, out / "r.sqlite")
    walk = run_walk(frames(open_camera(f"folder:{folder}")),
                    build_pipeline(out / "r.sqlite", embedder=embedder).core)
    timeline = render_to_wav(walk.cues, out / "audio")
    return {"wx_mmap_refused": ok in (-1, 2**64 - 1, ctypes.c_void_p(-1).value),
            "privileged_refused": fsuid == -1, "frames": walk.frames, "cues": len(walk.cues),
            "speech": sorted({e.speech for e in timeline if e.status == "played"}),
            "wav_bytes": (out / "audio" / "cues.wav").stat().st_size}


@pytest.mark.skipif(shutil.which("systemd-analyze") is None or not ctypes.util.find_library("seccomp"),
                    reason="systemd-analyze or libseccomp not installed")
def test_pipeline_runs_under_the_units_seccomp_filters(tmp_path):
    from tests.conftest import checkout_env, dataset
    dataset("gardens_point_walking")
    proc = subprocess.run([sys.executable, __file__, str(tmp_path)], capture_output=True,
                          text=True, timeout=300, cwd=REPO, env=checkout_env())
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-3000:])
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["wx_mmap_refused"] and result["privileged_refused"]  # filters in place
    assert result["frames"] == 12 and result["cues"] >= 2 and result["wav_bytes"] > 10_000
    assert result["speech"] == ["pyttsx3"], result  # no fallback was needed


if __name__ == "__main__":
    print(json.dumps(sandboxed_walk(Path(sys.argv[1]))))
