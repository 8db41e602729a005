"""Where presses come from, behind one interface: keyboard (development), a GPIO pin
(gpiozero, imported lazily) or a serial button (a microcontroller sending edges).

Every source delivers decoded gestures (``ButtonEvent`` short/long/double) through
``poll()`` (non-blocking, for the navigation loop) or by iteration (blocking).
"""

from __future__ import annotations

import logging
import queue
import sys
import threading
import time
from dataclasses import dataclass
from typing import Iterator, TextIO

from intoer_app.errors import ConfigError
from intoer_app.inputs.buttons import (DEFAULT_LABELS, DOUBLE, DOWN, LONG, SHORT, UP, ButtonEvent,
                                       PressDecoder)

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ButtonSettings:
    """TOML table ``[buttons]``: ``source`` as for ``open_buttons``; ``labels`` are the
    landmark labels stepped through by repeated presses while recording."""

    source: str = "none"
    long_s: float = 0.8
    double_s: float = 0.35
    label_window_s: float = 3.0
    labels: tuple[str, ...] = DEFAULT_LABELS


class ButtonSource:
    """Base: subclasses push gestures with ``_emit`` or raw edges with ``_edge``."""

    name = "buttons"

    def __init__(self, long_s: float = 0.8, double_s: float = 0.35) -> None:
        self._queue: queue.Queue[ButtonEvent] = queue.Queue()
        self._decoder = PressDecoder(long_s, double_s)
        self._lock = threading.Lock()
        self._stop = threading.Event()

    def start(self) -> "ButtonSource":
        return self

    def poll(self, now: float | None = None) -> list[ButtonEvent]:
        """All gestures completed so far (resolves pending short presses)."""
        with self._lock:
            for ev in self._decoder.tick(time.monotonic() if now is None else now):
                self._queue.put(ev)
        out = []
        while True:
            try:
                out.append(self._queue.get_nowait())
            except queue.Empty:
                return out

    def __iter__(self) -> Iterator[ButtonEvent]:
        while not self._stop.is_set():
            yield from self.poll()
            self._stop.wait(0.05)

    def close(self) -> None:
        self._stop.set()

    def _emit(self, kind: str, t: float | None = None) -> None:
        self._queue.put(ButtonEvent(time.monotonic() if t is None else t, kind))

    def _edge(self, kind: str, t: float | None = None) -> None:
        with self._lock:
            for ev in self._decoder.edge(kind, time.monotonic() if t is None else t):
                self._queue.put(ev)


class NullButtons(ButtonSource):
    name = "none"


KEY_GESTURES = {"": SHORT, "s": SHORT, "r": SHORT, "l": LONG, "w": LONG, "long": LONG,
                "d": DOUBLE, "double": DOUBLE}


class KeyboardButtons(ButtonSource):
    """Development stand-in: Enter = short press, ``l``/``w`` = long, ``d`` = double."""

    name = "keyboard"

    def __init__(self, stream: TextIO | None = None, **kw) -> None:
        super().__init__(**kw)
        self.stream = stream if stream is not None else sys.stdin
        self._thread: threading.Thread | None = None

    def start(self) -> "KeyboardButtons":
        self._thread = threading.Thread(target=self._run, name="keyboard-buttons", daemon=True)
        self._thread.start()
        return self

    def _run(self) -> None:
        while not self._stop.is_set():
            line = self.stream.readline()
            if not line:  # EOF (e.g. stdin is /dev/null under systemd): no keyboard
                return
            kind = KEY_GESTURES.get(line.strip().lower())
            if kind is None:
                log.info("keyboard: Enter = repeat/mark, l = where am I/confirm, d = double")
            else:
                self._emit(kind)


class GpioButton(ButtonSource):
    """A push button between ``pin`` (BCM numbering) and ground, via gpiozero."""

    def __init__(self, pin: int, *, bounce_s: float = 0.02, gpio_module=None, **kw) -> None:
        super().__init__(**kw)
        self.pin = pin
        self.name = f"gpio:{pin}"
        self._gz = gpio_module
        self.bounce_s = bounce_s
        self._button = None

    def start(self) -> "GpioButton":
        gz = self._gz
        if gz is None:
            try:
                import gpiozero as gz  # noqa: PLC0415 - only on the board
            except ImportError:
                raise ConfigError("gpio button: gpiozero is not installed "
                                  "(apt install python3-gpiozero, or pip install gpiozero)") from None
        try:
            self._button = gz.Button(self.pin, pull_up=True, bounce_time=self.bounce_s)
        except Exception as exc:  # noqa: BLE001 - gpiozero raises many pin errors
            raise ConfigError(f"gpio button: cannot use pin {self.pin} ({exc})") from None
        self._button.when_pressed = lambda *_: self._edge(DOWN)
        self._button.when_released = lambda *_: self._edge(UP)
        return self

    def close(self) -> None:
        super().close()
        if self._button is not None:
            self._button.close()
            self._button = None


SERIAL_EDGES = {"d": DOWN, "down": DOWN, "1": DOWN, "u": UP, "up": UP, "0": UP}
SERIAL_GESTURES = {"short": SHORT, "long": LONG, "double": DOUBLE}


class SerialButton(ButtonSource):
    """A microcontroller button on a serial port, one line per edge (``D``/``U``) or
    gesture (``short``/``long``/``double``). Reopens the port if it is unplugged."""

    def __init__(self, port: str, baudrate: int = 9600, **kw) -> None:
        super().__init__(**kw)
        self.port, self.baudrate = port, baudrate
        self.name = f"serial:{port}"
        self._thread: threading.Thread | None = None

    def start(self) -> "SerialButton":
        self._thread = threading.Thread(target=self._run, name="serial-button", daemon=True)
        self._thread.start()
        return self

    def _run(self) -> None:
        import serial  # noqa: PLC0415

        warned = False
        while not self._stop.is_set():
            try:
                with serial.Serial(self.port, self.baudrate, timeout=0.2) as ser:
                    warned = False
                    while not self._stop.is_set():
                        raw = ser.readline()
                        if raw:
                            self._line(raw.decode("ascii", errors="replace").strip().lower())
            except (serial.SerialException, OSError) as exc:
                if not warned:
                    log.warning("button on %s unavailable (%s); retrying", self.port, exc)
                    warned = True
                self._stop.wait(1.0)

    def _line(self, text: str) -> None:
        if text in SERIAL_EDGES:
            self._edge(SERIAL_EDGES[text])
        elif text in SERIAL_GESTURES:
            self._emit(SERIAL_GESTURES[text])

    def close(self) -> None:
        super().close()
        if self._thread is not None:
            self._thread.join(timeout=1.0)


def open_buttons(spec: str | None, **kw) -> ButtonSource:
    """``keyboard`` | ``gpio:PIN`` | ``serial:PORT[@BAUD]`` | ``none``; not started yet."""
    spec = (spec or "none").strip()
    kind, _, arg = spec.partition(":")
    if kind in ("none", ""):
        return NullButtons(**kw)
    if kind in ("keyboard", "stdin"):
        return KeyboardButtons(**kw)
    if kind == "gpio":
        if not arg.isdigit():
            raise ConfigError(f"--buttons {spec}: gpio needs a BCM pin number, e.g. gpio:17")
        return GpioButton(int(arg), **kw)
    if kind == "serial":
        port, _, baud = arg.partition("@")
        if not port:
            raise ConfigError(f"--buttons {spec}: serial needs a port, e.g. serial:/dev/ttyUSB0")
        return SerialButton(port, int(baud) if baud.isdigit() else 9600, **kw)
    raise ConfigError(f"--buttons {spec}: unknown button source (keyboard, gpio:PIN, "
                      "serial:PORT, none)")
