"""Owner-only files and folders, whatever the umask.

Route files hold thumbnails and a GNSS track of where a person lives and walks; session
folders hold every frame of a walk; cue WAVs and timelines say where they went. None of
it is for other users of the device, so each is created 0600 (folders 0700) explicitly:
a umask can only remove bits, and 0022 would leave them world-readable.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import IO

FILE_MODE = 0o600
DIR_MODE = 0o700


def private_dir(path: Path) -> Path:
    """Create ``path`` and any missing parents as 0700; folders that exist are left as
    they are (``/var/lib/intoer`` belongs to the service manager)."""
    path = Path(path)
    missing = []
    p = path
    while not p.exists():
        missing.append(p)
        p = p.parent
    for p in reversed(missing):
        try:
            p.mkdir(mode=DIR_MODE)
        except FileExistsError:
            continue  # made by someone else meanwhile: not ours to change
        os.chmod(p, DIR_MODE)
    return path


def open_private(path: Path, mode: str = "w", *, exclusive: bool = False, **kwargs) -> IO:
    """``open(path, mode)`` for writing, the file created (or truncated) as 0600;
    ``exclusive`` fails with FileExistsError if it is already there."""
    flags = os.O_WRONLY | os.O_CREAT | getattr(os, "O_CLOEXEC", 0)
    flags |= os.O_EXCL if exclusive else os.O_TRUNC
    fd = os.open(path, flags, FILE_MODE)
    try:
        os.fchmod(fd, FILE_MODE)
        return os.fdopen(fd, mode, **kwargs)
    except BaseException:
        os.close(fd)
        raise
