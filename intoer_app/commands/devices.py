"""`intoer devices`: which cameras and serial ports this board can see.

Works with nothing attached (every section says "none found"), so it is the first
thing to run when the wearable does not start.
"""

from __future__ import annotations

import argparse
import glob
import json
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("devices", help="list cameras and serial ports (GNSS, buttons)",
                       description="List OAK-D and RealSense cameras, V4L2 video devices and "
                                   "serial ports, with the --camera / --gnss spec to use.")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=run)


def video_devices(pattern: str = "/dev/video*") -> list[dict[str, str]]:
    found = []
    for dev in sorted(glob.glob(pattern), key=lambda d: (len(d), d)):
        node = Path(dev).name
        name_file = Path("/sys/class/video4linux") / node / "name"
        try:
            name = name_file.read_text().strip()
        except OSError:
            name = ""
        index = node.removeprefix("video")
        found.append({"device": dev, "name": name,
                      "spec": f"webcam:{index}" if index.isdigit() else f"webcam:{dev}"})
    return found


def serial_ports() -> list[dict[str, str]]:
    from serial.tools import list_ports

    return [{"device": p.device, "description": p.description or "", "hwid": p.hwid or "",
             "spec": f"--gnss {p.device}"} for p in sorted(list_ports.comports(), key=lambda p: p.device)]


def collect(dai_module=None, rs_module=None) -> dict[str, list[dict[str, str]]]:
    from intoer_app.capture.oak import list_oak_devices
    from intoer_app.capture.realsense import list_realsense_devices

    try:
        oak = list_oak_devices(dai_module)
    except Exception as exc:  # noqa: BLE001 - a broken USB stack must not hide the rest
        oak = [{"id": "", "name": f"error: {exc}", "state": ""}]
    for d in oak:
        d["spec"] = f"oak:{d['id']}" if d.get("id") else "oak"
    try:
        rs = list_realsense_devices(rs_module)
    except Exception as exc:  # noqa: BLE001
        rs = [{"id": "", "name": f"error: {exc}"}]
    for d in rs:
        d["spec"] = f"realsense:{d['id']}" if d.get("id") else "realsense"
    return {"oak": oak, "realsense": rs, "video": video_devices(), "serial": serial_ports()}


def render(found: dict[str, list[dict[str, str]]]) -> str:
    titles = {"oak": "OAK cameras (depthai)", "realsense": "RealSense cameras (pyrealsense2)",
              "video": "V4L2 video devices", "serial": "Serial ports (GNSS receiver, serial button)"}
    lines = []
    for key, title in titles.items():
        lines.append(f"{title}:")
        items = found.get(key, [])
        if not items:
            lines.append("  none found")
        for d in items:
            label = d.get("device") or d.get("id") or ""
            desc = d.get("name") or d.get("description") or ""
            extra = f" [{d['state']}]" if d.get("state") else ""
            lines.append(f"  {label}  {desc}{extra}  ->  {d['spec']}".replace("    ", "  "))
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    found = collect()
    print(json.dumps(found, indent=2) if args.json else render(found))
    return 0
