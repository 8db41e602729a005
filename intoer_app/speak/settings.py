"""Settings of the speak stage: ``AudioSettings`` is the TOML table ``[audio]``.

``AudioSettings`` carries the arbiter's knobs and the speech knobs (rate, voice, volume),
so one table configures everything heard; ``TtsSettings`` is what the speech worker
itself takes (``AudioSettings.tts_settings()`` builds it).
"""

from __future__ import annotations

from dataclasses import dataclass

from intoer_app.config import check_fields, setting
from intoer_app.speak.cue import Priority


# Limits shared by the worker's own settings and the [audio] keys that feed them.
_BACKEND = dict(choices=("auto", "pyttsx3", "espeak-ng"))
_RATE = dict(lo=60, hi=450)
_VOLUME = dict(lo=0, hi=1)
_TIMEOUT = dict(lo=0, lo_open=True, hi=600)
_SAMPLE_RATE = dict(lo=8000, hi=48000)  # speech is band-limited: more only costs CPU


@dataclass(frozen=True)
class TtsSettings:
    """What the speech worker takes; from TOML via ``AudioSettings.tts_settings()``."""

    backend: str = setting("auto", "auto (pyttsx3, else espeak-ng -w) | pyttsx3 | espeak-ng", **_BACKEND)
    rate: int = setting(165, "words per minute; a little slower than espeak's 175 default", **_RATE)
    voice: str | None = setting(None, 'espeak voice name/id, e.g. "en-gb"; unset = system default')
    volume: float = setting(0.8, "0..1 of the safe peak (speech peaks at PEAK_DBFS * volume)", **_VOLUME)
    timeout_s: float = setting(5.0, "a render that takes longer means the worker hangs", **_TIMEOUT)
    start_timeout_s: float = setting(20.0, "spawn + imports on a slow, busy CPU", **_TIMEOUT)
    espeak_path: str = setting("espeak-ng", "the espeak-ng program")
    driver: str = setting("espeak", "pyttsx3 driver name")
    sample_rate: int = setting(22050, "output rate; other synthesizer rates are resampled", **_SAMPLE_RATE)
    cache_size: int = setting(64, "rendered phrases kept (cues repeat a lot)", lo=0)

    def __post_init__(self) -> None:
        check_fields(self, "speech:")


@dataclass(frozen=True)
class AudioSettings:
    """Everything heard (TOML table ``[audio]``): arbiter, output device, speech."""

    max_age_s: float = setting(4.0, "a waiting cue older than this is dropped, not spoken late",
                               lo=0, lo_open=True)
    urgent_max_age_s: float = setting(10.0, "the same for urgent cues", lo=0, lo_open=True)
    preempt_min_priority: int = setting(int(Priority.HIGH), "cues of this priority or more may cut a lower"
                                        " one (0 low .. 3 urgent)", choices=tuple(int(p) for p in Priority))
    earcon_gap_s: float = setting(0.08, "silence between earcon and words", lo=0, hi=5)
    pause_s: float = setting(0.25, "silence kept after each cue before the next starts", lo=0, hi=5)
    device: str | None = setting(None, 'ALSA device for aplay -D, e.g. "plughw:1,0"; unset = the default')
    sample_rate: int = setting(22050, "output sample rate in Hz", **_SAMPLE_RATE)
    # Speech (passed to the worker as TtsSettings; see there).
    speech: bool = setting(True, "false: earcons only")
    tts_backend: str = setting("auto", "auto (pyttsx3, else espeak-ng -w) | pyttsx3 | espeak-ng", **_BACKEND)
    rate: int = setting(165, "words per minute", **_RATE)
    voice: str | None = setting(None, 'espeak voice, e.g. "en-gb"; unset = system default')
    volume: float = setting(0.8, "0..1 of the safe peak", **_VOLUME)
    tts_timeout_s: float = setting(5.0, "the watchdog replaces a worker silent for this long", **_TIMEOUT)

    def __post_init__(self) -> None:
        check_fields(self, "[audio]")

    def tts_settings(self) -> TtsSettings:
        return TtsSettings(backend=self.tts_backend, rate=self.rate, voice=self.voice,
                           volume=self.volume, timeout_s=self.tts_timeout_s,
                           sample_rate=self.sample_rate)
