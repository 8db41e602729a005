"""A GNSS receiver stood in for by a REAL pseudo-terminal pair, for the tests that read
NMEA through pyserial (``test_live_gnss.py``, ``test_faults_gnss.py``,
``test_cli_gnss.py``): sentences with their checksums, the pty, a waiting helper, and a
thread that sends one constant fix the way a receiver repeats its position."""

from __future__ import annotations

import os
import threading
import time
import tty
from typing import Callable


def nmea(body: str) -> str:
    """A sentence with its correct checksum (XOR of the body)."""
    cs = 0
    for ch in body:
        cs ^= ord(ch)
    return f"${body}*{cs:02X}"


def gga(lat: float, lon: float, hdop: float = 1.0, satellites: int = 9) -> str:
    """A GGA sentence with a GPS fix at (``lat``, ``lon``) degrees (to 0.0001 minute,
    0.2 m, as receivers write it)."""
    def dm(value: float, width: int) -> str:
        deg, minutes = divmod(round(abs(value) * 600000), 600000)
        return f"{deg:0{width}d}{minutes / 10000:07.4f}"
    ns, ew = ("S" if lat < 0 else "N"), ("W" if lon < 0 else "E")
    return nmea(f"GPGGA,120000.00,{dm(lat, 2)},{ns},{dm(lon, 3)},{ew},1,{satellites:02d},"
                f"{hdop:.1f},30.0,M,40.0,M,,")


class Receiver:
    """A pty pair standing in for a USB GNSS receiver; ``path`` is a stable symlink the
    way /dev/serial/by-id/... is, so the reader can reopen it after a replug."""

    def __init__(self, link) -> None:
        self.link = link
        self.plug()

    def plug(self) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        if self.link.is_symlink():
            self.link.unlink()
        self.link.symlink_to(os.ttyname(self.slave))

    def unplug(self) -> None:
        os.close(self.master)
        os.close(self.slave)
        self.link.unlink()

    def write(self, text: str) -> None:
        os.write(self.master, text.encode("latin-1"))


def wait_for(cond, timeout=5.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.02)
    return False


class FixStream:
    """A thread that writes ``sentence`` to ``rx`` every ``period_s`` from once
    ``start_when()`` is true (at once if None) until ``stop()``: a receiver repeating
    one position. Writes never block: while no program reads the port the pty's buffer
    fills and sentences are dropped, as a receiver's are with nothing listening (the
    reader flushes what is waiting when it opens the port)."""

    def __init__(self, rx: Receiver, sentence: str, period_s: float = 0.05,
                 start_when: Callable[[], bool] | None = None) -> None:
        self.rx, self.line = rx, (sentence + "\r\n").encode("latin-1")
        self.period_s, self.start_when = period_s, start_when
        self.sent = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="fix-stream", daemon=True)

    def __enter__(self) -> "FixStream":
        os.set_blocking(self.rx.master, False)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)

    def _run(self) -> None:
        while self.start_when is not None and not self.start_when():
            if self._stop.wait(0.005):
                return
        while not self._stop.is_set():
            try:
                os.write(self.rx.master, self.line)
                self.sent += 1
            except BlockingIOError:
                pass
            self._stop.wait(self.period_s)
