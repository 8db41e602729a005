"""Settings of the speak stage: ``AudioSettings`` is the TOML table ``[audio]``.

``AudioSettings`` carries the arbiter's knobs and the speech knobs (rate, voice, volume),
so one table configures everything heard; ``TtsSettings`` is what the speech worker
itself takes (``AudioSettings.tts_settings()`` builds it).
"""

from __future__ import annotations

from dataclasses import dataclass

from intoer_app.errors import ConfigError
from intoer_app.speak.cue import Priority


@dataclass(frozen=True)
class TtsSettings:
    """What the speech worker takes; from TOML via ``AudioSettings.tts_settings()``."""

    backend: str = "auto"  # auto (pyttsx3, else espeak-ng -w) | pyttsx3 | espeak-ng
    rate: int = 165  # words per minute; a little slower than espeak's 175 default
    voice: str | None = None  # espeak voice name/id, e.g. "en-gb"; None = system default
    volume: float = 0.8  # 0..1 of the safe peak (speech peaks at PEAK_DBFS * volume)
    timeout_s: float = 5.0  # a render that takes longer means the worker hangs
    start_timeout_s: float = 20.0  # spawn + imports on a slow, busy CPU
    espeak_path: str = "espeak-ng"
    driver: str = "espeak"  # pyttsx3 driver name
    sample_rate: int = 22050  # output rate; other synthesizer rates are resampled
    cache_size: int = 64  # rendered phrases kept (cues repeat a lot)

    def __post_init__(self) -> None:
        if self.backend not in ("auto", "pyttsx3", "espeak-ng"):
            raise ConfigError(f"speech: backend must be auto, pyttsx3 or espeak-ng, "
                              f"not {self.backend!r}")
        if not 0.0 <= self.volume <= 1.0:
            raise ConfigError(f"speech: volume {self.volume} not in [0, 1]")
        if not 60 <= self.rate <= 450:
            raise ConfigError(f"speech: rate {self.rate} words/min not in 60..450")
        if self.timeout_s <= 0 or self.start_timeout_s <= 0:
            raise ConfigError("speech: timeouts must be > 0 s")


@dataclass(frozen=True)
class AudioSettings:
    """Everything heard (TOML table ``[audio]``): arbiter, output device, speech."""

    max_age_s: float = 4.0  # a waiting cue older than this is dropped, not spoken late
    urgent_max_age_s: float = 10.0
    preempt_min_priority: int = int(Priority.HIGH)  # HIGH/URGENT may cut a lower cue
    earcon_gap_s: float = 0.08  # silence between earcon and words
    pause_s: float = 0.25  # silence kept after each cue before the next starts
    device: str | None = None  # ALSA device for aplay (-D), e.g. "plughw:1,0"
    sample_rate: int = 22050
    # Speech (passed to the worker as TtsSettings; see there).
    speech: bool = True  # False: earcons only
    tts_backend: str = "auto"  # auto (pyttsx3, else espeak-ng -w) | pyttsx3 | espeak-ng
    rate: int = 165  # words per minute
    voice: str | None = None  # espeak voice, e.g. "en-gb"; None = system default
    volume: float = 0.8  # 0..1 of the safe peak
    tts_timeout_s: float = 5.0  # the watchdog replaces a worker silent for this long

    def __post_init__(self) -> None:
        if self.max_age_s <= 0 or self.urgent_max_age_s <= 0:
            raise ConfigError("audio: max ages must be > 0 s")
        if self.preempt_min_priority not in [int(p) for p in Priority]:
            raise ConfigError(f"audio: preempt_min_priority must be one of 0..3, "
                              f"not {self.preempt_min_priority}")
        if self.earcon_gap_s < 0 or self.pause_s < 0:
            raise ConfigError("audio: gaps must be >= 0 s")
        self.tts_settings()  # validates the speech fields

    def tts_settings(self) -> TtsSettings:
        return TtsSettings(backend=self.tts_backend, rate=self.rate, voice=self.voice,
                           volume=self.volume, timeout_s=self.tts_timeout_s,
                           sample_rate=self.sample_rate)
