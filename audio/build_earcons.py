"""Write the generated earcons to audio/*.wav and their SHA-256 to audio/checksums.sha256.

    python audio/build_earcons.py [--check]

The WAVs are build artifacts of ``intoer_app.speak.earcons`` (the app generates the same
samples in memory); ``--check`` regenerates them in memory and fails if any file or
checksum differs, so a changed design cannot silently diverge from the committed files.
"""

from __future__ import annotations

import argparse
import hashlib
import io
import sys
from pathlib import Path

from intoer_app.speak.earcons import SAMPLE_RATE, make_all
from intoer_app.speak.wavio import write_wav

HERE = Path(__file__).resolve().parent


def render() -> dict[str, bytes]:
    """File name -> WAV bytes for every earcon."""
    out = {}
    for name, samples in make_all(SAMPLE_RATE).items():
        buf = io.BytesIO()
        write_wav(buf, samples, SAMPLE_RATE)
        out[f"{name}.wav"] = buf.getvalue()
    return out


def checksums(files: dict[str, bytes]) -> str:
    return "".join(f"{hashlib.sha256(b).hexdigest()}  {n}\n" for n, b in sorted(files.items()))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="verify instead of writing")
    ap.add_argument("--dir", type=Path, default=HERE, help="output folder (default: audio/)")
    args = ap.parse_args(argv)
    files = render()
    sums = checksums(files)
    if args.check:
        bad = [n for n, b in files.items()
               if not (args.dir / n).is_file() or (args.dir / n).read_bytes() != b]
        sums_path = args.dir / "checksums.sha256"
        if not sums_path.is_file() or sums_path.read_text() != sums:
            bad.append("checksums.sha256")
        if bad:
            print(f"{args.dir}: out of date: {', '.join(bad)} (run audio/build_earcons.py)",
                  file=sys.stderr)
            return 1
        print(f"{args.dir}: {len(files)} earcons up to date")
        return 0
    args.dir.mkdir(parents=True, exist_ok=True)
    for n, b in files.items():
        (args.dir / n).write_bytes(b)
    (args.dir / "checksums.sha256").write_text(sums)
    print(f"wrote {len(files)} earcons and checksums.sha256 to {args.dir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
