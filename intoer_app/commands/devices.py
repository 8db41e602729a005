"""`intoer devices`: which cameras and serial ports this board can see.

Works with nothing attached (every section says "none found"), so it is the first
thing to run when the wearable does not start. A camera library that is not installed
is said as such, with the install command, and not as "none found": the cable is fine.
"""

from __future__ import annotations

import argparse
import glob
import importlib.util
import json
from pathlib import Path

USB_BUS = Path("/dev/bus/usb")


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


def library_installed(module: str) -> bool:
    """Whether a camera library can be imported here, without importing it."""
    return importlib.util.find_spec(module) is not None


def problems(dai_module=None, rs_module=None, usb_bus: Path = USB_BUS) -> dict[str, str]:
    """Per section, the line said instead of a bare "none found" when the section cannot
    list anything: a missing library, or no USB bus at all (what depthai's own
    "USB protocol not available" warning means)."""
    from intoer_app.capture import oak, realsense

    out = {}
    if dai_module is None and not library_installed("depthai"):
        out["oak"] = f"library not installed: {oak.INSTALL_HINT}"
    elif dai_module is None and not usb_bus.is_dir():
        out["oak"] = f"none found: no USB bus visible here ({usb_bus} is absent)"
    if rs_module is None and not library_installed("pyrealsense2"):
        out["realsense"] = f"library not installed: {realsense.INSTALL_HINT}"
    return out


def collect(dai_module=None, rs_module=None, usb_bus: Path = USB_BUS) -> dict:
    """Devices per section, and ``problems`` (section -> why it may be empty)."""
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
    return {"oak": oak, "realsense": rs, "video": video_devices(), "serial": serial_ports(),
            "problems": problems(dai_module, rs_module, usb_bus)}


def render(found: dict) -> str:
    titles = {"oak": "OAK cameras (depthai)", "realsense": "RealSense cameras (pyrealsense2)",
              "video": "V4L2 video devices", "serial": "Serial ports (GNSS receiver, serial button)"}
    lines = []
    for key, title in titles.items():
        lines.append(f"{title}:")
        items = found.get(key, [])
        problem = found.get("problems", {}).get(key)
        if not items:
            lines.append(f"  {problem or 'none found'}")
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
