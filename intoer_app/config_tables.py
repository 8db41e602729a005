"""Every TOML table and every settings flag, by name: what ``load_settings`` checks against.

The parts declare their own settings with ``config.setting`` (``FlowParams``,
``PolicySettings``, ``AudioSettings``, ``CameraSettings`` below). The realtime, GNSS and
button dataclasses predate that; their descriptions and limits are declared here, against
their own fields and defaults, until they move next to the fields.
"""

from __future__ import annotations

from dataclasses import dataclass

from intoer_app.config import Flag, Setting, Table, check_fields, register_extra, setting
from intoer_app.gnss.reader import GnssSettings
from intoer_app.inputs.sources import ButtonSettings
from intoer_app.match.params import FlowParams
from intoer_app.nav.policy import PolicySettings
from intoer_app.nav.realtime import RealtimeSettings
from intoer_app.speak.settings import AudioSettings


@dataclass(frozen=True)
class CameraSettings:
    """TOML table ``[camera]``: the keyword options of ``capture.camera.open_camera``."""

    width: int = setting(640, "colour stream width requested from a live camera, pixels", lo=16, hi=8192)
    height: int = setting(480, "colour stream height requested from a live camera, pixels", lo=16, hi=8192)
    fps: float = setting(10.0, "frame rate asked of a live camera; the nominal rate of an image folder",
                         lo=0.1, hi=240)
    paced: bool = setting(False, "replay recordings at their recorded rate, not as fast as possible")

    def __post_init__(self) -> None:
        check_fields(self, "[camera]")


_POSITIVE_S = dict(lo=0, lo_open=True, hi=3600)
BAUD_RATES = (1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600)

register_extra(RealtimeSettings, {
    "max_fps": Setting("cap on frames processed per second, lower saves battery (0 = no cap)", lo=0, hi=240),
    "stats_every_s": Setting("how often the latency line is logged", **_POSITIVE_S),
})
register_extra(GnssSettings, {
    "port": Setting('serial NMEA receiver, e.g. "/dev/ttyACM0" (empty = none)'),
    "baudrate": Setting("serial speed of the receiver", choices=BAUD_RATES),
    "max_age_s": Setting("a fix older than this counts as no fix", **_POSITIVE_S),
})
register_extra(ButtonSettings, {
    "source": Setting("landmark / where-am-I button", pattern=r"|none|keyboard|stdin|gpio:\d+|serial:[^@]+(@\d+)?",
                      pattern_doc="none, keyboard, gpio:PIN or serial:PORT[@BAUD]"),
    "long_s": Setting("a press held this long is a long press", lo=0.05, hi=10),
    "double_s": Setting("two presses within this are a double press", lo=0.05, hi=10),
    "label_window_s": Setting("recording: repeated presses within this step through the labels",
                              **_POSITIVE_S),
    "labels": Setting("landmark labels stepped through by repeated presses while recording",
                      pattern=r".*\S.*", pattern_doc="a non-blank string", min_items=1),
})

TABLES: dict[str, Table] = {t.name: t for t in (
    Table("camera", CameraSettings), Table("match", FlowParams), Table("policy", PolicySettings),
    Table("audio", AudioSettings), Table("realtime", RealtimeSettings), Table("gnss", GnssSettings),
    Table("buttons", ButtonSettings))}

# Flags that set one key each; ``settings_table`` reads whichever a command has.
FLAGS: tuple[Flag, ...] = (
    Flag("fps", "camera", "fps"), Flag("paced", "camera", "paced"),
    Flag("c", "match", "c"), Flag("k_plus_1", "match", "k_plus_1"), Flag("window", "match", "window"),
    Flag("verbosity", "policy", "verbosity"), Flag("max_fps", "realtime", "max_fps"),
    Flag("gnss", "gnss", "port"), Flag("buttons", "buttons", "source"),
)
