"""Short generated earcons: one distinct sound per cue kind, safe for bone conduction.

Generated in numpy (no sound files needed at run time; ``audio/*.wav`` are the same
sounds written by ``audio/build_earcons.py`` for listening and for the checksums).
Every note has raised-cosine fades so nothing clicks, and every earcon peaks at
``PEAK_DBFS`` (-6 dBFS) at most: bone-conduction transducers distort and buzz near
full scale, and the user wears them for a whole walk.
"""

from __future__ import annotations

import numpy as np

SAMPLE_RATE = 22050
PEAK_DBFS = -7.0  # a little below the -6 dBFS limit, so rounding never crosses it
FADE_S = 0.006

# name -> list of notes (start_s, duration_s, frequency_hz, harmonics, decay_per_s)
_DESIGNS: dict[str, list[tuple[float, float, float, tuple[float, ...], float]]] = {
    # One soft high blip: "still on route".
    "tick": [(0.0, 0.035, 1568.0, (1.0,), 30.0)],
    # Falling minor third, buzzy (odd harmonics): something is wrong.
    "off_route": [(0.0, 0.16, 698.5, (1.0, 0.0, 0.35, 0.0, 0.15), 2.0),
                  (0.19, 0.24, 523.3, (1.0, 0.0, 0.35, 0.0, 0.15), 2.0)],
    # Rising fifth, pure: all good again.
    "back_on_route": [(0.0, 0.12, 587.3, (1.0, 0.2), 3.0),
                      (0.15, 0.18, 880.0, (1.0, 0.2), 3.0)],
    # Bell-like single strike: a landmark is coming.
    "landmark": [(0.0, 0.30, 987.8, (1.0, 0.5, 0.0, 0.25), 9.0)],
    # A bell struck twice, rising a fourth (E6, A6), above the "ahead" bell: the
    # landmark is here -- told apart from "ahead" even when the words are cut.
    "landmark_reached": [(0.0, 0.16, 1318.5, (1.0, 0.5, 0.0, 0.25), 9.0),
                         (0.18, 0.26, 1760.0, (1.0, 0.5, 0.0, 0.25), 9.0)],
    # Rising major arpeggio: the end of the route.
    "arrived": [(0.0, 0.11, 523.3, (1.0, 0.3), 4.0), (0.13, 0.11, 659.3, (1.0, 0.3), 4.0),
                (0.26, 0.24, 784.0, (1.0, 0.3), 4.0)],
    # Three low pulses: the camera sees nothing.
    "camera_lost": [(0.0, 0.08, 330.0, (1.0, 0.6, 0.4), 0.0),
                    (0.14, 0.08, 330.0, (1.0, 0.6, 0.4), 0.0),
                    (0.28, 0.08, 330.0, (1.0, 0.6, 0.4), 0.0)],
}

NAMES: tuple[str, ...] = tuple(_DESIGNS)


def _note(dur: float, freq: float, harmonics: tuple[float, ...], decay: float,
          sr: int) -> np.ndarray:
    n = int(round(dur * sr))
    t = np.arange(n) / sr
    x = sum(a * np.sin(2 * np.pi * freq * (k + 1) * t) for k, a in enumerate(harmonics) if a)
    x = x * np.exp(-decay * t)
    nf = min(int(FADE_S * sr), n // 2)
    ramp = 0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, nf))
    x[:nf] *= ramp
    x[n - nf:] *= ramp[::-1]
    return x


def make_earcon(name: str, sample_rate: int = SAMPLE_RATE) -> np.ndarray:
    """The earcon ``name`` as mono int16 samples at ``sample_rate`` (deterministic)."""
    try:
        notes = _DESIGNS[name]
    except KeyError:
        raise KeyError(f"unknown earcon {name!r} (known: {', '.join(NAMES)})") from None
    end = max(start + dur for start, dur, *_ in notes)
    out = np.zeros(int(round(end * sample_rate)) + 1)
    for start, dur, freq, harmonics, decay in notes:
        x = _note(dur, freq, harmonics, decay, sample_rate)
        i = int(round(start * sample_rate))
        out[i:i + len(x)] += x
    peak = 10 ** (PEAK_DBFS / 20) * 32767
    out = out / np.max(np.abs(out)) * peak
    return np.round(out).astype(np.int16)


def make_all(sample_rate: int = SAMPLE_RATE) -> dict[str, np.ndarray]:
    return {name: make_earcon(name, sample_rate) for name in NAMES}


def peak_dbfs(samples: np.ndarray) -> float:
    peak = float(np.max(np.abs(samples.astype(np.int32)))) if len(samples) else 0.0
    return -np.inf if peak == 0 else 20 * np.log10(peak / 32768.0)
