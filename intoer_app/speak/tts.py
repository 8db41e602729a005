"""Text to speech in a separate worker process, guarded by a watchdog.

pyttsx3 is known to hang in ``runAndWait`` and to misbehave across threads on Linux
(nateshmbhat/pyttsx3 #126, #194; RapidWareTech/pyttsx #54 ...), and ``save_to_file``
has a history of silently writing nothing (#142). So synthesis runs in its own
``multiprocessing`` (spawn) process that renders text to a WAV with pyttsx3's
``save_to_file`` on the espeak(-ng) driver and sends the samples back. If the worker
does not answer within ``timeout_s`` it is killed and a fresh one started; if pyttsx3
fails for an utterance, backend ``auto`` renders it with ``espeak-ng -w`` instead. The
utterance a hung or dead worker held is rendered again by its replacement, once, if the
caller says it is still current (a cue that became old news meanwhile is not). When
speech fails entirely ``render`` returns None and the arbiter still plays the earcon.
"""

from __future__ import annotations

import itertools
import logging
import multiprocessing as mp
import threading
from dataclasses import asdict, dataclass
from typing import Callable

import numpy as np

from intoer_app.speak.settings import TtsSettings

__all__ = ["Speech", "SpeechWorker", "TtsSettings"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Speech:
    samples: np.ndarray  # int16 mono at TtsSettings.sample_rate
    sample_rate: int
    backend: str  # "pyttsx3" or "espeak-ng": which renderer produced it

    @property
    def duration_s(self) -> float:
        return len(self.samples) / self.sample_rate


class SpeechWorker:
    """Owns one worker process at a time; every call is synchronous with a deadline.

    Not for use from several threads at once (the arbiter's thread is the only user);
    a lock makes accidental concurrent use safe rather than fast.
    """

    def __init__(self, settings: TtsSettings | None = None, peak_dbfs: float = -7.0) -> None:
        self.settings = settings or TtsSettings()
        self._peak = 10 ** (peak_dbfs / 20) * 32767 * self.settings.volume
        self._ctx = mp.get_context("spawn")
        self._proc = None
        self._conn = None
        self._ids = itertools.count(1)
        self._lock = threading.Lock()
        self._cache: dict[str, Speech] = {}
        self.restarts = 0
        self.respoken = 0  # utterances rendered again after their worker was replaced
        self.backend_info = "not started"
        self._warned: set[str] = set()

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> bool:
        """Start the worker; False (with one warning) when it cannot start."""
        with self._lock:
            return self._spawn()

    def _spawn(self) -> bool:
        self._kill()
        parent, child = self._ctx.Pipe()
        from intoer_app.speak import _tts_worker

        proc = self._ctx.Process(target=_tts_worker.main, args=(child, asdict(self.settings)),
                                 name="intoer-tts", daemon=True)
        proc.start()
        child.close()
        self._proc, self._conn = proc, parent
        ok = False
        if parent.poll(self.settings.start_timeout_s):
            try:
                tag, ok, info = parent.recv()
                self.backend_info = str(info)
            except (EOFError, OSError, ValueError):
                ok, self.backend_info = False, "worker exited during start"
        else:
            self.backend_info = f"worker did not start within {self.settings.start_timeout_s} s"
        if not ok:
            self._warn_once("start", f"speech unavailable ({self.backend_info}); "
                                     "earcons only")
            self._kill()
        return ok

    def _kill(self) -> None:
        if self._conn is not None:
            self._conn.close()
        if self._proc is not None:
            if self._proc.is_alive():
                self._proc.kill()
            self._proc.join(2.0)
        self._proc, self._conn = None, None

    def close(self) -> None:
        with self._lock:
            if self._conn is not None:
                try:
                    self._conn.send(None)
                except (OSError, BrokenPipeError):
                    pass
                if self._proc is not None:
                    self._proc.join(1.0)
            self._kill()

    @property
    def pid(self) -> int | None:
        return self._proc.pid if self._proc is not None and self._proc.is_alive() else None

    # ------------------------------------------------------------------ requests
    def _request(self, op: str, arg, timeout: float):
        """(ok, payload); on no answer within ``timeout`` the worker is replaced."""
        if self._conn is None and not self._spawn():
            return False, "speech worker not running"
        req_id = next(self._ids)
        try:
            self._conn.send((req_id, op, arg))
            if self._conn.poll(timeout):
                rid, ok, payload = self._conn.recv()
                if rid == req_id:
                    return ok, payload
                reason = f"answer to request {rid} instead of {req_id}"
            else:
                reason = f"no answer within {timeout:.1f} s"
        except (EOFError, OSError, BrokenPipeError) as exc:
            reason = f"worker died ({exc.__class__.__name__})"
        log.warning("speech worker (pid %s): %s; restarting it", self.pid, reason)
        self.restarts += 1
        self._spawn()
        return False, reason

    def ping(self) -> int | None:
        with self._lock:
            ok, payload = self._request("ping", None, self.settings.timeout_s)
            return payload if ok else None

    def stall(self, seconds: float) -> bool:
        """Diagnostic: make the worker sleep ``seconds``. Returns False when the watchdog
        had to replace it (used by the tests to prove hang recovery with a real process)."""
        with self._lock:
            ok, _ = self._request("sleep", float(seconds), self.settings.timeout_s)
            return ok

    def fail_next_render(self, how: str, seconds: float = 0.0) -> bool:
        """Diagnostic: the worker will ``"stall"`` (sleep ``seconds``) or ``"die"`` on the
        next render, as a hung or crashed synthesizer does (the tests prove with a real
        process that the utterance it held is still spoken)."""
        with self._lock:
            ok, _ = self._request("fail_next", (how, float(seconds)), self.settings.timeout_s)
            return ok

    def render(self, text: str, still_current: Callable[[], bool] | None = None
               ) -> Speech | None:
        """Speech for ``text``, or None when speech failed (the caller plays earcons).

        When the worker had to be replaced during the request, the new one renders
        ``text`` once more if ``still_current()`` (default: yes) -- otherwise the cue it
        held would be lost to the restart, and progress cues have no earcon to fall
        back on."""
        text = " ".join(str(text).split())
        if not text:  # pyttsx3/espeak crash on empty input (pyttsx3 #140)
            return None
        with self._lock:
            if text in self._cache:
                return self._cache[text]
            restarts = self.restarts
            ok, payload = self._request("render", text, self.settings.timeout_s)
            if not ok and self.restarts > restarts and self._conn is not None \
                    and (still_current is None or still_current()):
                log.warning("speech worker replaced while rendering %r; rendering it again", text)
                self.respoken += 1
                ok, payload = self._request("render", text, self.settings.timeout_s)
            if not ok or payload is None:
                self._warn_once("render:" + str(payload)[:60],
                                f"speech failed for {text!r}: {payload}")
                return None
            sr, pcm, backend, note = payload
            speech = Speech(self._condition(np.frombuffer(pcm, dtype="<i2"), sr),
                            self.settings.sample_rate, backend)
            if backend != "pyttsx3" and self.settings.backend == "auto":
                self._warn_once("fallback", f"{note}; speaking through espeak-ng -w")
            if len(self._cache) >= self.settings.cache_size:
                self._cache.pop(next(iter(self._cache)))
            self._cache[text] = speech
            return speech

    def _condition(self, x: np.ndarray, sr: int) -> np.ndarray:
        """Resample to the output rate, trim silence, and set a safe, even loudness."""
        x = x.astype(np.float64)
        if sr != self.settings.sample_rate and len(x):
            n = int(round(len(x) * self.settings.sample_rate / sr))
            x = np.interp(np.arange(n) * sr / self.settings.sample_rate, np.arange(len(x)), x)
        loud = np.flatnonzero(np.abs(x) > 0.01 * (np.max(np.abs(x)) if len(x) else 0))
        if len(loud):
            pad = int(0.03 * self.settings.sample_rate)
            x = x[max(0, loud[0] - pad):loud[-1] + pad]
        peak = np.max(np.abs(x)) if len(x) else 0.0
        if peak > 0:
            x = x * (self._peak / peak)
        nf = min(len(x) // 2, int(0.005 * self.settings.sample_rate))
        if nf:
            ramp = np.linspace(0.0, 1.0, nf)
            x[:nf] *= ramp
            x[len(x) - nf:] *= ramp[::-1]
        return np.round(x).astype(np.int16)

    def _warn_once(self, key: str, message: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            log.warning(message)
