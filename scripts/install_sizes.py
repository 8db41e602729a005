"""Installed size of every distribution in a site-packages folder, and who needs it.

    python scripts/install_sizes.py [SITE_PACKAGES]   (default: this interpreter's)

Sizes are the sum of the files each distribution's RECORD lists (apparent size, byte
code included), so they add up to what ``du --apparent-size`` reports for the folder.
"needed by" names the installed distributions that require it on this platform (their
extras left out, the project's own extras shown as ``intoer-app[EXTRA]``), so the table
shows which of the project's requirements pulls in what.
"""

from __future__ import annotations

import importlib.metadata as md
import os
import re
import sys
import sysconfig

from packaging.requirements import Requirement  # a dependency of onnxruntime and pip


def _name(text: str) -> str:
    return re.sub(r"[-_.]+", "-", text).lower()


def sizes(site: str) -> list[tuple[str, str, int, list[str]]]:
    """(name, version, bytes, needed by) per distribution in ``site``, largest first."""
    dists = list(md.distributions(path=[site]))
    needed: dict[str, set[str]] = {}
    for d in dists:
        name = _name(d.metadata["Name"])
        extras = d.metadata.get_all("Provides-Extra") or [] if name == "intoer-app" else []
        for text in d.requires or []:
            req = Requirement(text)
            for extra in [""] + extras:
                if req.marker is None or req.marker.evaluate({"extra": extra}):
                    who = f"{name}[{extra}]" if extra else name
                    needed.setdefault(_name(req.name), set()).add(who)
                    break
    rows = []
    for d in dists:
        total = 0
        for f in d.files or []:
            try:
                total += os.lstat(d.locate_file(f)).st_size
            except OSError:
                pass
        name = _name(d.metadata["Name"])
        rows.append((name, d.version, total, sorted(needed.get(name, ()))))
    return sorted(rows, key=lambda r: -r[2])


def main(argv: list[str]) -> int:
    site = argv[0] if argv else sysconfig.get_paths()["purelib"]
    rows = sizes(site)
    print(f"{'MB':>7}  distribution (needed by)")
    for name, version, total, who in rows:
        print(f"{total / 1e6:7.1f}  {name} {version}" + (f"  ({', '.join(who)})" if who else ""))
    print(f"{sum(r[2] for r in rows) / 1e6:7.1f}  total, {len(rows)} distributions in {site}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
