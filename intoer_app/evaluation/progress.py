"""A small text progress bar on stderr (no dependency): long evaluations say how far they are.

Embedding a folder, recording a route and navigating a walk through the matcher can each
take minutes (Nordland); silence for that long looks like a hang.
"""

from __future__ import annotations

import sys
import time
from typing import Callable, Iterable, Iterator, TextIO, TypeVar

T = TypeVar("T")


class ProgressBar:
    """``with ProgressBar("embed db", n) as bar: bar.update()``.

    On a terminal the bar redraws in place at most 10 times a second; elsewhere (logs,
    pytest) it prints a line every ``every_s`` seconds and one when done, so a long run
    is never silent and captured output stays short.
    """

    def __init__(self, label: str, total: int, stream: TextIO | None = None, width: int = 30,
                 every_s: float = 10.0, clock: Callable[[], float] = time.monotonic) -> None:
        self.label, self.total, self.width = label, max(int(total), 0), width
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.every_s = every_s
        self.clock = clock
        self.done = 0
        self._t0 = clock()
        self._last = self._t0 if not self.tty else 0.0

    def __enter__(self) -> "ProgressBar":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _line(self) -> str:
        frac = self.done / self.total if self.total else 1.0
        fill = int(round(frac * self.width))
        el = self.clock() - self._t0
        eta = el / self.done * (self.total - self.done) if self.done else 0.0
        return (f"{self.label} [{'#' * fill}{'.' * (self.width - fill)}] "
                f"{self.done}/{self.total} {el:5.1f}s" + (f" eta {eta:4.0f}s" if self.done < self.total else ""))

    def update(self, n: int = 1) -> None:
        self.done = min(self.done + n, self.total)
        now = self.clock()
        if self.tty and (now - self._last > 0.1 or self.done == self.total):
            self._last = now
            self.stream.write("\r" + self._line())
            self.stream.flush()
        elif not self.tty and self.done < self.total and now - self._last >= self.every_s:
            self._last = now
            self.stream.write(self._line() + "\n")
            self.stream.flush()

    def close(self) -> None:
        self.stream.write(("\r" if self.tty else "") + self._line() + "\n")
        self.stream.flush()


def counted(items: Iterable[T], label: str, total: int, stream: TextIO | None = None,
            after: str | None = None, **bar) -> Iterator[T]:
    """``items`` unchanged, one bar step per item the consumer has finished with (an item
    counts when the next one is asked for), for loops that pull items themselves
    (``record_route``, ``run_walk``). ``after`` is printed once the items are exhausted,
    for work that follows them without a bar of its own."""
    with ProgressBar(label, total, stream, **bar) as pbar:
        for item in items:
            yield item
            pbar.update()
    if after:
        out = stream if stream is not None else sys.stderr
        out.write(after + "\n")
        out.flush()
