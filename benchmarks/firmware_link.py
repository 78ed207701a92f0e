"""Link timing of the serial robot controller: the Python firmware emulator against the reference firmware's
AVR build in simavr (scara_firmware_sim), both on a pty, measured from the host side with pyserial.

Figures per firmware: HELLO -> HELLO_ACK round trip, the JOINT_STATE period, and the command -> motion latency
(a JOINT_VELOCITY step until the first JOINT_STATE whose velocity shows it). Median, p99 and max; JSON out.

    python benchmarks/firmware_link.py --json results/firmware_link.json [--repeat 50]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import serial

from ibvs_common.processes import ManagedProcess
from ibvs_core.files import write_atomically
from scara_driver_sim import protocol as p

FIRMWARES = {"emulator": "scara_driver_sim.firmware_emulator", "avr_simavr": "scara_driver_sim.firmware_sim"}


def frames_until(port: serial.Serial, decoder: p.FrameDecoder, wanted, timeout: float = 2.0):
    """Read until ``wanted(frame)``; returns (frame, time) or (None, None)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for frame in decoder.feed(port.read(4096)):
            if wanted(frame):
                return frame, time.monotonic()
        time.sleep(0.0005)
    return None, None


def figures(values: list[float]) -> dict[str, float]:
    array = 1e3 * np.array(values)
    return {"median_ms": float(np.median(array)), "p99_ms": float(np.percentile(array, 99)),
            "max_ms": float(array.max()), "samples": int(len(array))}


def measure(module: str, repeat: int) -> dict:
    folder = Path(tempfile.mkdtemp(prefix="firmware_link_"))
    link = folder / "tty"
    firmware = ManagedProcess("firmware", [sys.executable, "-m", module, "--link", str(link)], dict(os.environ))
    try:
        deadline = time.monotonic() + 60.0
        while not link.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        port = serial.Serial(str(link), 115200, timeout=0)
        decoder = p.FrameDecoder()
        round_trips, periods, motion = [], [], []
        for k in range(repeat):
            sent = time.monotonic()
            port.write(p.encode(p.HELLO, k, p.pack(p.HELLO, p.PROTOCOL_VERSION, p.JOINTS)))
            frame, received = frames_until(port, decoder, lambda f: f.type == p.HELLO_ACK)
            if frame is not None:
                round_trips.append(received - sent)
        last = None
        while len(periods) < 5 * repeat:
            frame, received = frames_until(port, decoder, lambda f: f.type == p.JOINT_STATE)
            if frame is None:
                break
            if last is not None:
                periods.append(received - last)
            last = received
        for k in range(repeat):
            speed = 0.05 if k % 2 == 0 else -0.05
            sent = time.monotonic()
            port.write(p.encode(p.JOINT_VELOCITY, k, p.pack(p.JOINT_VELOCITY, 0.0, 0.0, 0.0, speed)))
            frame, received = frames_until(port, decoder, lambda f, s=speed: f.type == p.JOINT_STATE and
                                           abs(p.unpack(f)[8] - s) < 0.01)
            if frame is not None:
                motion.append(received - sent)
        port.write(p.encode(p.JOINT_VELOCITY, 0, p.pack(p.JOINT_VELOCITY, 0.0, 0.0, 0.0, 0.0)))
        port.close()
        return {"hello_round_trip": figures(round_trips), "joint_state_period": figures(periods),
                "command_to_motion": figures(motion)}
    finally:
        firmware.stop()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, default=Path("results/firmware_link.json"))
    parser.add_argument("--repeat", type=int, default=50)
    args = parser.parse_args()
    report = {name: measure(module, args.repeat) for name, module in FIRMWARES.items()}
    print("| firmware | HELLO round trip median / p99 (ms) | JOINT_STATE period median / p99 (ms) | "
          "command -> motion median / p99 (ms) |")
    print("|---|---|---|---|")
    for name, row in report.items():
        print(f"| {name} | {row['hello_round_trip']['median_ms']:.1f} / {row['hello_round_trip']['p99_ms']:.1f} | "
              f"{row['joint_state_period']['median_ms']:.1f} / {row['joint_state_period']['p99_ms']:.1f} | "
              f"{row['command_to_motion']['median_ms']:.1f} / {row['command_to_motion']['p99_ms']:.1f} |")
    write_atomically(args.json, json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
