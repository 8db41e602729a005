"""The speech worker process: text in, WAV samples out (runs under multiprocessing spawn).

Kept apart from the app because pyttsx3 is known to hang in ``runAndWait`` and to
misbehave when driven from several threads; in its own process a hang costs one
``kill`` and a restart (see ``tts.SpeechWorker``). Imports only the standard library and
pyttsx3, so a restart is quick.

Protocol over a ``multiprocessing`` pipe: the worker first sends
``("ready", ok, info)``; then answers each ``(req_id, op, arg)`` with
``(req_id, ok, payload)``. ``op`` is ``"render"`` (payload: ``(sample_rate, pcm_bytes,
backend, note)`` or an error string; ``note`` says why pyttsx3 was not used),
``"sleep"`` (diagnostic: sleeps ``arg`` seconds, used to prove the watchdog replaces a
worker that stops answering), ``"fail_next"`` (diagnostic: ``arg = (how, seconds)``, the
next render stalls ``seconds`` (how ``"stall"``) or the process exits without answering
(how ``"die"``), to prove the utterance is rendered again by the replacement) or
``"ping"``. ``None`` ends it.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
import time
import wave


def _silence_stdout() -> None:
    # pyttsx3's espeak driver prints "Audio saved to ..." for every file.
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.close(devnull)


def _read(path: str) -> tuple[int, bytes]:
    with wave.open(path, "rb") as w:
        if w.getnchannels() != 1 or w.getsampwidth() != 2:
            raise RuntimeError(f"unexpected WAV format from the synthesizer: {path}")
        return w.getframerate(), w.readframes(w.getnframes())


class _Pyttsx3:
    def __init__(self, cfg: dict) -> None:
        import pyttsx3  # imported here: a broken install must not break the CLI fallback

        self.engine = pyttsx3.init(cfg.get("driver") or "espeak")
        self.engine.setProperty("rate", int(cfg["rate"]))
        self.engine.setProperty("volume", 1.0)  # loudness is set by the arbiter
        if cfg.get("voice"):
            self.engine.setProperty("voice", cfg["voice"])

    def render(self, text: str, path: str) -> tuple[int, bytes]:
        if os.path.exists(path):
            os.remove(path)
        self.engine.save_to_file(text, path)
        self.engine.runAndWait()
        if not os.path.exists(path) or os.path.getsize(path) <= 44:
            raise RuntimeError("pyttsx3 save_to_file wrote no audio")
        return _read(path)


def _espeak_cli(cfg: dict, text: str, path: str) -> tuple[int, bytes]:
    cmd = [cfg["espeak_path"], "-w", path, "-s", str(int(cfg["rate"])), "-a", "100"]
    if cfg.get("voice"):
        cmd += ["-v", cfg["voice"]]
    cmd += ["--", text]
    proc = subprocess.run(cmd, capture_output=True, timeout=cfg["timeout_s"], check=False)
    if proc.returncode != 0 or not os.path.exists(path) or os.path.getsize(path) <= 44:
        err = proc.stderr.decode(errors="replace").strip().splitlines()
        raise RuntimeError(f"{cfg['espeak_path']} failed (rc {proc.returncode})"
                           + (f": {err[-1]}" if err else ""))
    return _read(path)


def main(conn, cfg: dict) -> None:
    _silence_stdout()
    backend = cfg["backend"]
    tts = None
    info = "espeak-ng"
    if backend in ("pyttsx3", "auto"):
        try:
            tts = _Pyttsx3(cfg)
            info = "pyttsx3"
        except Exception as exc:  # noqa: BLE001 - reported to the parent as text
            info = f"pyttsx3 unavailable: {exc}"
            if backend == "pyttsx3":
                conn.send(("ready", False, info))
                return
    tmpdir = tempfile.mkdtemp(prefix="intoer-tts-")
    path = os.path.join(tmpdir, "utterance.wav")
    if tts is not None:
        try:  # warm up: loads the voice before the first real cue
            tts.render("ready", path)
        except Exception:  # noqa: BLE001 - the first render may fail; requests retry
            pass
    conn.send(("ready", True, info))
    fail_next: tuple[str, float] | None = None
    try:
        while True:
            try:
                msg = conn.recv()
            except EOFError:
                return
            if msg is None:
                return
            req_id, op, arg = msg
            if op == "ping":
                conn.send((req_id, True, os.getpid()))
            elif op == "sleep":
                time.sleep(float(arg))
                conn.send((req_id, True, None))
            elif op == "fail_next":
                fail_next = (str(arg[0]), float(arg[1]))
                conn.send((req_id, True, None))
            elif op == "render":
                if fail_next is not None:
                    how, seconds = fail_next
                    fail_next = None
                    if how == "die":
                        os._exit(3)
                    time.sleep(seconds)
                errors = []
                result = None
                for _ in range(2 if tts is not None else 0):
                    # pyttsx3 now and then writes nothing (seen on a fresh worker's first
                    # utterance); one retry is cheap, synthesis takes a few ms.
                    try:
                        sr, pcm = tts.render(arg, path)
                        result = (sr, pcm, "pyttsx3", "; ".join(errors))
                        break
                    except Exception as exc:  # noqa: BLE001
                        errors.append(f"pyttsx3: {exc}")
                if result is None and backend in ("espeak-ng", "auto"):
                    try:
                        sr, pcm = _espeak_cli(cfg, arg, path)
                        result = (sr, pcm, "espeak-ng", "; ".join(errors))
                    except Exception as exc:  # noqa: BLE001
                        errors.append(f"espeak-ng: {exc}")
                conn.send((req_id, True, result) if result else (req_id, False, "; ".join(errors)))
            else:
                conn.send((req_id, False, f"unknown op {op!r}"))
    finally:
        try:
            if os.path.exists(path):
                os.remove(path)
            os.rmdir(tmpdir)
        except OSError:
            pass
