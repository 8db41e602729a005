"""Generated earcons: distinct, quiet enough for bone conduction, click-free, committed."""

from __future__ import annotations

import hashlib
import itertools
import sys
from pathlib import Path

import numpy as np
import pytest

from intoer_app.speak.earcons import NAMES, SAMPLE_RATE, make_all, make_earcon, peak_dbfs
from intoer_app.speak.wavio import read_wav

AUDIO = Path(__file__).resolve().parents[1] / "audio"


def spectrum(x: np.ndarray) -> np.ndarray:
    s = np.abs(np.fft.rfft(x.astype(np.float64), 16384))
    return s / np.linalg.norm(s)


def test_every_cue_earcon_exists():
    assert set(NAMES) == {"tick", "off_route", "back_on_route", "landmark", "landmark_reached",
                          "arrived", "camera_lost"}
    from intoer_app.nav.policy import EARCONS
    from intoer_app.speak.cue import CueKind
    assert set(EARCONS.values()) <= set(NAMES)
    # "ahead" and "reached" must not sound the same (issue 12.3)
    assert EARCONS[CueKind.LANDMARK_AHEAD] != EARCONS[CueKind.LANDMARK_REACHED]


@pytest.mark.parametrize("name", NAMES)
def test_volume_length_and_fades(name):
    x = make_earcon(name)
    assert x.dtype == np.int16
    assert peak_dbfs(x) <= -6.0
    assert 0.02 <= len(x) / SAMPLE_RATE <= 0.6
    peak = np.abs(x.astype(np.int32)).max()
    ms = SAMPLE_RATE // 1000
    # Faded in and out: the first and last millisecond stay far below the peak.
    assert np.abs(x[:ms].astype(np.int32)).max() < 0.1 * peak
    assert np.abs(x[-ms:].astype(np.int32)).max() < 0.1 * peak


def test_earcons_are_spectrally_distinct():
    specs = {n: spectrum(x) for n, x in make_all().items()}
    for a, b in itertools.combinations(NAMES, 2):
        sim = float(specs[a] @ specs[b])
        assert sim < 0.6, f"{a} and {b} sound alike (spectral cosine {sim:.2f})"


def test_committed_wavs_match_generator_and_checksums():
    sys.path.insert(0, str(AUDIO))
    try:
        import build_earcons
    finally:
        sys.path.remove(str(AUDIO))
    assert build_earcons.main(["--check", "--dir", str(AUDIO)]) == 0
    sums = dict(reversed(line.split("  ")) for line in
                (AUDIO / "checksums.sha256").read_text().splitlines())
    assert set(sums) == {f"{n}.wav" for n in NAMES}
    for fname, digest in sums.items():
        assert hashlib.sha256((AUDIO / fname).read_bytes()).hexdigest() == digest
        x, sr = read_wav(AUDIO / fname)
        assert sr == SAMPLE_RATE
        assert np.array_equal(x, make_earcon(fname[:-4]))
