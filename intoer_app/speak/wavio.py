"""Mono 16-bit WAV read/write with the standard library (no extra dependency)."""

from __future__ import annotations

import wave
from pathlib import Path

import numpy as np

from intoer_app.errors import IntoerError


class AudioFileError(IntoerError):
    """A WAV file cannot be read or is not mono 16-bit."""


def write_wav(path, samples: np.ndarray, sample_rate: int) -> None:
    """Write to a path or a binary file object."""
    with wave.open(str(path) if isinstance(path, (str, Path)) else path, "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(int(sample_rate))
        w.writeframes(np.asarray(samples, dtype="<i2").tobytes())


def read_wav(path: str | Path) -> tuple[np.ndarray, int]:
    """(int16 samples, sample rate) of a mono 16-bit WAV."""
    try:
        with wave.open(str(path), "rb") as w:
            if w.getnchannels() != 1 or w.getsampwidth() != 2:
                raise AudioFileError(f"{path}: expected mono 16-bit WAV, got "
                                     f"{w.getnchannels()} channel(s) x {8 * w.getsampwidth()} bit")
            data = w.readframes(w.getnframes())
            return np.frombuffer(data, dtype="<i2").astype(np.int16), w.getframerate()
    except (OSError, EOFError, wave.Error) as exc:
        raise AudioFileError(f"{path}: cannot read WAV ({exc})") from None
