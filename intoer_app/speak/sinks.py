"""Where the arbiter's audio goes: the ALSA device through ``aplay``, or a WAV + timeline.

One small interface (``Sink``): ``play`` starts a sound at a time on the engine's clock,
``stop`` cuts it (pre-emption), ``record`` logs what happened to every cue. ``aplay``
(alsa-utils, present on Raspberry Pi OS) runs as a subprocess per sound, so cutting a
cue is a ``kill``; no audio library or callback thread is needed.
"""

from __future__ import annotations

import csv
import logging
import shutil
import subprocess
import tempfile
import time
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Callable, Protocol

import numpy as np

from intoer_app.private import open_private, private_dir
from intoer_app.speak.wavio import write_wav

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TimelineEntry:
    """One row of ``timeline.csv``: what happened to one cue."""

    time_s: float  # start of playback (played/preempted) or time of the decision (dropped)
    cue: str  # CueKind value
    text: str
    duration_s: float  # audio actually played (0 for dropped)
    status: str  # played | preempted | dropped
    reason: str = ""  # for dropped: stale | superseded | closing; for preempted: by which cue
    priority: int = 1
    issued_s: float = 0.0  # when the policy issued it (engine clock)
    speech: str = ""  # pyttsx3 | espeak-ng | none (earcon only) | failed


TIMELINE_COLUMNS = [f.name for f in fields(TimelineEntry)]


class Sink(Protocol):
    sample_rate: int

    def play(self, samples: np.ndarray, start_s: float) -> None: ...
    def stop(self, at_s: float) -> None: ...
    def record(self, entry: TimelineEntry) -> None: ...
    def close(self) -> None: ...


class WavTimelineSink:
    """Everything into ONE WAV (sounds placed at their start times, silence between)
    plus a timeline CSV. Used for tests, replays, ``intoer demo`` and as the device's
    fallback.

    The WAV starts at the first sound (``origin_s``: the earliest played or preempted
    timeline row's ``time_s`` is WAV time 0), so a stream stamped on the boot clock does
    not begin with hours of silence. Sounds are written as they come: only the
    latest, which a pre-emption may still cut, is held in memory, so a day-long walk
    never needs the whole recording in memory.
    """

    def __init__(self, wav_path: str | Path, csv_path: str | Path | None = None,
                 sample_rate: int = 22050) -> None:
        self.wav_path = Path(wav_path)
        self.csv_path = Path(csv_path) if csv_path else self.wav_path.with_name("timeline.csv")
        self.sample_rate = sample_rate
        self.entries: list[TimelineEntry] = []
        self.origin_s: float | None = None
        self._wav = None
        self._wav_fh = None
        self._written = 0  # samples written so far
        self._pending: list = []  # [start_sample, samples] of the latest sound
        self._closed = False

    @classmethod
    def in_dir(cls, directory: str | Path, sample_rate: int = 22050) -> "WavTimelineSink":
        d = private_dir(Path(directory))
        return cls(d / "cues.wav", d / "timeline.csv", sample_rate)

    def _sample(self, t_s: float) -> int:
        return int(round((t_s - (self.origin_s or 0.0)) * self.sample_rate))

    def play(self, samples: np.ndarray, start_s: float) -> None:
        if self.origin_s is None:
            self.origin_s = float(start_s)
        start = max(self._sample(start_s), self._written)
        if self._pending:
            self._flush(until=start)
        self._pending = [start, np.asarray(samples, np.int16)]

    def stop(self, at_s: float) -> None:
        if self._pending:
            start, x = self._pending
            keep = max(0, self._sample(at_s) - start)
            if keep < len(x):
                x = x[:keep].astype(np.float64)
                nf = min(len(x), int(0.004 * self.sample_rate))  # no click at the cut
                if nf:
                    x[len(x) - nf:] *= np.linspace(1.0, 0.0, nf)
                self._pending[1] = np.round(x).astype(np.int16)

    def record(self, entry: TimelineEntry) -> None:
        self.entries.append(entry)

    def _open_wav(self) -> None:
        import wave

        private_dir(self.wav_path.parent)  # what was said, and when, is the wearer's only
        self._wav_fh = open_private(self.wav_path, "wb")
        self._wav = wave.open(self._wav_fh, "wb")
        self._wav.setnchannels(1)
        self._wav.setsampwidth(2)
        self._wav.setframerate(int(self.sample_rate))

    def _flush(self, until: int | None = None) -> None:
        """Write the latest sound (cut where the next one starts) after the silence."""
        start, x = self._pending
        self._pending = []
        if until is not None:
            x = x[:max(0, until - start)]
        if self._wav is None:
            self._open_wav()
        gap = start - self._written
        while gap > 0:
            n = min(gap, 1 << 20)
            self._wav.writeframes(np.zeros(n, "<i2").tobytes())
            gap -= n
        self._wav.writeframes(np.asarray(x, "<i2").tobytes())
        self._written = start + len(x)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self._pending:
            self._flush()
        if self._wav is None:
            self._open_wav()
        self._wav.close()
        self._wav_fh.close()
        write_timeline(self.csv_path, self.entries)


def write_timeline(path: str | Path, entries: list[TimelineEntry]) -> None:
    """``timeline.csv``: one row per cue decision, in time order, owner-only (what was
    said, and when, is the wearer's only)."""
    with open_private(Path(path), "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=TIMELINE_COLUMNS)
        w.writeheader()
        for e in sorted(entries, key=lambda e: e.time_s):
            row = asdict(e)
            row["time_s"] = f"{e.time_s:.3f}"
            row["duration_s"] = f"{e.duration_s:.3f}"
            row["issued_s"] = f"{e.issued_s:.3f}"
            w.writerow(row)


def read_timeline(path: str | Path) -> list[dict]:
    with Path(path).open(newline="") as fh:
        return list(csv.DictReader(fh))


class DeviceSink:
    """Plays through ``aplay`` (one killable subprocess per sound).

    Without a working device (no ``aplay``, no ALSA card, aplay failing) it falls back
    to a ``WavTimelineSink`` in ``fallback_dir`` and says so, so a headless run still
    leaves a record of what would have been heard. While falling back it probes the
    device again before a sound, at most every ``reprobe_s`` seconds, and plays through
    it as soon as it answers: earphones plugged in during the walk are used. ``probe``
    (returns None when the device works, else why not) defaults to a short silent
    ``aplay``; tests without a sound card pass their own.
    """

    def __init__(self, fallback_dir: str | Path | None = None, device: str | None = None,
                 aplay: str = "aplay", sample_rate: int = 22050, *,
                 probe: Callable[[], str | None] | None = None, reprobe_s: float = 2.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.sample_rate = sample_rate
        self.device = device
        self.aplay = shutil.which(aplay)
        self.fallback_dir = Path(fallback_dir) if fallback_dir else \
            Path(tempfile.gettempdir()) / "intoer-audio"
        self._wav: WavTimelineSink | None = None  # kept once made: holds every fallback cue
        self._falling_back = False
        self._proc: subprocess.Popen | None = None
        self._tmp = Path(tempfile.mkdtemp(prefix="intoer-play-"))
        self._n = 0
        self._probe_fn = probe or self._probe
        self.reprobe_s = reprobe_s
        self._clock = clock
        self._probed_at = clock()
        self.recoveries = 0
        problem = self._probe_fn()
        if problem:
            self._fall_back(problem)

    @property
    def fallback(self) -> WavTimelineSink | None:
        """The WAV being written instead of the device; None while the device plays."""
        return self._wav if self._falling_back else None

    def _cmd(self, path: str) -> list[str]:
        cmd = [self.aplay, "-q"]
        if self.device:
            cmd += ["-D", self.device]
        return cmd + [path]

    def _probe(self) -> str | None:
        if self.aplay is None:
            return "aplay not found (install alsa-utils)"
        path = self._tmp / "probe.wav"
        write_wav(path, np.zeros(int(0.02 * self.sample_rate), np.int16), self.sample_rate)
        try:
            proc = subprocess.run(self._cmd(str(path)), capture_output=True, timeout=5)
        except (OSError, subprocess.TimeoutExpired) as exc:
            return f"aplay failed to start ({exc})"
        if proc.returncode != 0:
            err = proc.stderr.decode(errors="replace").strip().splitlines()
            return f"aplay: {err[-1] if err else f'exit status {proc.returncode}'}"
        return None

    def _fall_back(self, problem: str) -> None:
        if self._wav is None:
            self._wav = WavTimelineSink.in_dir(self.fallback_dir, self.sample_rate)
        self._falling_back = True
        self._proc = None  # a dead aplay must not count against the device once it is back
        self._probed_at = self._clock()
        log.warning("no audio device (%s); writing cues to %s instead (probing again every "
                    "%.0f s)", problem, self._wav.wav_path, self.reprobe_s)

    def _reprobe(self) -> None:
        """While falling back: is the device there now? (at most every ``reprobe_s``)"""
        if self._clock() - self._probed_at < self.reprobe_s:
            return
        self._probed_at = self._clock()
        if self._probe_fn() is None:
            self._falling_back = False
            self.recoveries += 1
            log.warning("audio device answers again; speaking through it")

    def play(self, samples: np.ndarray, start_s: float) -> None:
        if self._falling_back:
            self._reprobe()
        if self.fallback is not None:
            self.fallback.play(samples, start_s)
            return
        prev = self._proc
        if prev is not None and prev.poll() not in (None, 0):
            err = (prev.stderr.read() if prev.stderr else b"").decode(errors="replace").strip()
            self._fall_back(f"aplay: {err.splitlines()[-1] if err else prev.returncode}")
            self.fallback.play(samples, start_s)
            return
        self.stop(start_s)
        self._n += 1
        path = self._tmp / f"cue{self._n % 4}.wav"
        write_wav(path, samples, self.sample_rate)
        try:
            self._proc = subprocess.Popen(self._cmd(str(path)), stdout=subprocess.DEVNULL,
                                          stderr=subprocess.PIPE)
        except OSError as exc:
            self._fall_back(f"aplay failed to start ({exc})")
            self.fallback.play(samples, start_s)

    def stop(self, at_s: float) -> None:
        if self.fallback is not None:
            self.fallback.stop(at_s)
            return
        if self._proc is not None and self._proc.poll() is None:
            self._proc.kill()
            self._proc.wait(2)
        self._proc = None

    def record(self, entry: TimelineEntry) -> None:
        if self.fallback is not None:
            self.fallback.record(entry)
        else:
            log.debug("cue %s", entry)

    def close(self) -> None:
        if self._proc is not None and self._proc.poll() is None:
            self._proc.wait(10)
        if self._wav is not None:  # also when the device came back: what went there
            self._wav.close()
        shutil.rmtree(self._tmp, ignore_errors=True)
