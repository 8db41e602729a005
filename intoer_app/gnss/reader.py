"""The serial edge of GNSS: a thread that reads NMEA and keeps the latest fix.

An unplugged receiver (``SerialException``/``OSError``, the port vanishing) drops to
"no fix" at once and the port is reopened with bounded backoff until it returns, so
GNSS trouble never interrupts a walk; frames simply carry ``gnss=None`` meanwhile.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from dataclasses import dataclass
from typing import Callable

import serial

from intoer_app.capture.frame import Frame, GnssFix
from intoer_app.capture.reconnect import Backoff, CameraEvent
from intoer_app.gnss.nmea import LineAssembler, NmeaCounters, NmeaDecoder

log = logging.getLogger(__name__)

@dataclass(frozen=True)
class GnssSettings:
    """TOML table ``[gnss]``: ``port`` empty = no receiver (e.g. /dev/ttyACM0, or a
    /dev/serial/by-id/... link, which survives replugging into another USB socket)."""

    port: str = ""
    baudrate: int = 9600
    max_age_s: float = 5.0


GNSS_LOST = "gnss_lost"
GNSS_BACK = "gnss_back"


class GnssReader:
    """``start()`` the thread, ``latest()`` from any thread, ``close()`` at exit.

    ``max_age_s``: a fix older than this is reported as no fix (the receiver went
    quiet without the port failing).
    """

    def __init__(self, port: str, baudrate: int = 9600, *, max_age_s: float = 5.0,
                 backoff: Backoff | None = None,
                 on_event: Callable[[CameraEvent], None] | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.port, self.baudrate, self.max_age_s = port, baudrate, max_age_s
        self.backoff = backoff or Backoff(initial_s=0.5, max_s=5.0)
        self.on_event = on_event
        self.events: queue.Queue[CameraEvent] = queue.Queue()
        self.clock = clock
        self.connected = False
        self.disconnects = 0
        self.reconnects = 0
        self._decoder = NmeaDecoder()
        self._lines = LineAssembler()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._ser: serial.Serial | None = None
        self._warned_missing = False

    @property
    def counters(self) -> NmeaCounters:
        with self._lock:
            return NmeaCounters(**vars(self._decoder.counters))

    def start(self) -> "GnssReader":
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="gnss-reader", daemon=True)
        self._thread.start()
        return self

    def latest(self, now: float | None = None) -> GnssFix | None:
        with self._lock:
            return self._decoder.latest(self.clock() if now is None else now, self.max_age_s)

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        self._close_port()
        c = self.counters
        if c.glued or c.out_of_range or c.jumps:
            log.warning("gnss: %d impossible fix(es) dropped (%d out of range, %d impossible "
                        "moves, %d glued lines) of %d lines", c.glued + c.out_of_range + c.jumps,
                        c.out_of_range, c.jumps, c.glued, c.lines)

    # --- thread ---------------------------------------------------------------------
    def _run(self) -> None:
        delays = None
        while not self._stop.is_set():
            if self._ser is None:
                if not self._open():
                    delays = delays or self.backoff.delays()
                    if self._stop.wait(next(delays, self.backoff.max_s)):
                        break
                    continue
                delays = None
            try:
                chunk = self._ser.read(self._ser.in_waiting or 1)
            except (serial.SerialException, OSError, TypeError) as exc:
                # TypeError: pyserial's read on a port closed under it by another thread.
                self._lost(exc)
                continue
            if chunk:
                now = self.clock()
                lines = self._lines.feed(chunk)
                with self._lock:
                    for line in lines:
                        self._decoder.feed(line, now)

    def _open(self) -> bool:
        try:
            self._ser = serial.Serial(self.port, self.baudrate, timeout=0.2)
        except (serial.SerialException, OSError, ValueError) as exc:
            if not self._warned_missing:
                log.warning("gnss: cannot open %s (%s); continuing without GNSS, will retry",
                            self.port, exc)
                self._warned_missing = True
            self._ser = None
            return False
        self._lines.reset()
        if self.disconnects:
            self.reconnects += 1
            log.warning("gnss: receiver on %s is back", self.port)
            self._emit(GNSS_BACK, self.port)
        else:
            log.info("gnss: reading %s at %d baud", self.port, self.baudrate)
        self.connected = True
        self._warned_missing = False
        return True

    def _lost(self, exc: BaseException) -> None:
        self.disconnects += 1
        self.connected = False
        with self._lock:
            self._decoder.fix = None
            self._decoder.fix_time = None
        log.warning("gnss: receiver on %s lost (%s); no fix until it returns", self.port, exc)
        self._emit(GNSS_LOST, str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
        self._close_port()
        self._warned_missing = True  # already said it is gone; no second line per retry

    def _close_port(self) -> None:
        ser, self._ser = self._ser, None
        if ser is not None:
            try:
                ser.close()
            except (serial.SerialException, OSError):
                pass

    def _emit(self, kind: str, detail: str) -> None:
        event = CameraEvent(self.clock(), kind, detail)
        self.events.put(event)
        if self.on_event is not None:
            self.on_event(event)


class GnssCamera:
    """Wraps a Camera so each frame carries the latest fix and its age."""

    def __init__(self, camera, gnss: GnssReader) -> None:
        self.camera, self.gnss = camera, gnss
        self.name = camera.name
        self.live = bool(getattr(camera, "live", False))

    @property
    def events(self):
        return getattr(self.camera, "events", None)

    def open(self) -> None:
        self.camera.open()

    def read(self) -> Frame | None:
        frame = self.camera.read()
        if frame is not None:
            frame.gnss = self.gnss.latest()
        return frame

    def close(self) -> None:
        self.camera.close()

    def stop(self) -> None:
        stop = getattr(self.camera, "stop", None)
        if stop is not None:
            stop()
