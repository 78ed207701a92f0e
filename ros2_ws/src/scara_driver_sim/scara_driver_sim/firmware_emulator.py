"""``scara_firmware_emulator``: the SCARA controller firmware, emulated on a pseudo-terminal.

Speaks ``docs/serial_protocol.md`` on a pty whose slave path is linked at ``--link`` (a stable name the
driver opens, as udev would give a real adapter). Joint model: each joint follows its velocity set-point
with a first-order lag, inside the robot's joint limits (it stops at a limit). It answers HELLO, sends
JOINT_STATE at ``--rate`` Hz and HEARTBEAT at 10 Hz, homes at once on HOME (its joints know their position), and
stops the joints (flag HEARTBEAT_LOST) when no
valid frame has come from the host for ``--host-timeout`` s, until a new velocity command arrives.

Faults for tests: ``--corrupt-rate`` (a random byte of an outgoing frame flipped), ``--drop-rate`` (random
outgoing bytes lost), ``--unplug-after/--unplug-for`` (the pty disappears and comes back under the same link),
``--stall-after/--stall-for`` (the firmware stops answering but keeps the port open).
"""
from __future__ import annotations

import argparse
import os
import select
import signal
import sys
import time
import tty
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from scara_description.kinematics import ScaraKinematics
from scara_driver_sim import protocol as p

FIRMWARE_VERSION = 0x0102
VELOCITY_TIME_CONSTANT = 0.02


class JointModel:
    """Four joints following velocity set-points inside their limits."""

    def __init__(self, start: np.ndarray, kinematics: ScaraKinematics) -> None:
        self.q = np.array(start, dtype=float)
        self.qdot = np.zeros(4)
        self.target = np.zeros(4)
        self.kinematics = kinematics

    def step(self, dt: float) -> bool:
        """Advance by ``dt``; True when a joint is held at a limit."""
        limits = self.kinematics.velocity_limits
        self.qdot += (np.clip(self.target, -limits, limits) - self.qdot) * min(1.0, dt / VELOCITY_TIME_CONSTANT)
        q = self.q + self.qdot * dt
        low, high = self.kinematics.lower, self.kinematics.upper
        at_limit = (q < low) | (q > high)
        self.q = np.clip(q, low, high)
        self.qdot[at_limit] = 0.0
        return bool(at_limit.any())


class FirmwareEmulator:
    """The protocol's firmware side on one pty (recreated after an emulated unplug)."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.rng = np.random.default_rng(args.seed)
        self.model = JointModel(np.array(args.start), ScaraKinematics())
        self.decoder = p.FrameDecoder()
        self.sequence = 0
        self.estop = self.suction = self.heartbeat_lost = False
        self.homed = 0
        self.at_limit = False
        self.last_host_frame = time.monotonic()
        self.master: int | None = None
        self.slave: int | None = None
        self.link = Path(args.link)

    def plug(self) -> None:
        """Open a new pty and point the link at it."""
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        self.link.parent.mkdir(parents=True, exist_ok=True)
        temporary = self.link.with_suffix(".new")
        temporary.unlink(missing_ok=True)
        temporary.symlink_to(os.ttyname(self.slave))
        temporary.replace(self.link)
        self.decoder = p.FrameDecoder()
        print(f"firmware emulator: {self.link} -> {os.ttyname(self.slave)}", flush=True)

    def unplug(self) -> None:
        """Close the pty and remove the link (the host sees the device vanish)."""
        self.link.unlink(missing_ok=True)
        for fd in (self.master, self.slave):
            if fd is not None:
                os.close(fd)
        self.master = self.slave = None
        print("firmware emulator: unplugged", flush=True)

    def send(self, message_type: int, payload: bytes) -> None:
        """One frame to the host, with the configured corruption and byte loss."""
        frame = bytearray(p.encode(message_type, self.sequence, payload))
        self.sequence = (self.sequence + 1) & 0xFFFF
        if self.rng.random() < self.args.corrupt_rate:
            frame[self.rng.integers(len(frame))] ^= 1 << int(self.rng.integers(8))
        if self.args.drop_rate > 0.0:
            frame = bytearray(b for b in frame if self.rng.random() >= self.args.drop_rate)
        try:
            os.write(self.master, bytes(frame))
        except OSError:
            pass

    def handle(self, frame: p.Frame) -> None:
        """React to one checked frame from the host."""
        self.last_host_frame = time.monotonic()
        try:
            values = p.unpack(frame)
        except p.MalformedPayload as exc:
            self.send(p.ERROR, p.pack_error(2, str(exc)))
            return
        if frame.type == p.HELLO:
            version, joints = values
            if version != p.PROTOCOL_VERSION or joints != p.JOINTS:
                self.send(p.ERROR, p.pack_error(1, f"unsupported protocol {version} or joint count {joints}"))
                return
            self.send(p.HELLO_ACK, p.pack(p.HELLO_ACK, p.PROTOCOL_VERSION, p.JOINTS, FIRMWARE_VERSION,
                                          b"scara-emulator"))
        elif frame.type == p.JOINT_VELOCITY:
            self.heartbeat_lost = False
            self.model.target = np.zeros(4) if self.estop else np.array(values)
        elif frame.type == p.ESTOP:
            self.estop = bool(values[0])
            if self.estop:
                self.model.target = np.zeros(4)
        elif frame.type == p.GRIPPER:
            self.suction = bool(values[0])
        elif frame.type == p.HOME:
            self.homed |= int(values[0]) & 0x0F

    def flags(self) -> int:
        """JOINT_STATE flags."""
        return ((p.FLAG_ESTOP if self.estop else 0) | (p.FLAG_HEARTBEAT_LOST if self.heartbeat_lost else 0) |
                (p.FLAG_SUCTION | p.FLAG_PART_HELD if self.suction else 0) | (p.FLAG_AT_LIMIT if self.at_limit else 0) |
                (p.FLAG_HOMED if self.homed == 0x0F else 0))

    def run(self, stop: list[bool]) -> None:
        """Serve until ``stop[0]``."""
        args = self.args
        self.plug()
        start = last = time.monotonic()
        next_state = next_heartbeat = start
        heartbeat = 0
        unplugged = False
        while not stop[0]:
            now = time.monotonic()
            elapsed = now - start
            if args.unplug_after >= 0 and args.unplug_after <= elapsed < args.unplug_after + args.unplug_for:
                if not unplugged:
                    self.unplug()
                    unplugged = True
                time.sleep(0.01)
                continue
            if unplugged:
                self.plug()
                unplugged = False
                self.last_host_frame = now
            stalled = args.stall_after >= 0 and args.stall_after <= elapsed < args.stall_after + args.stall_for
            readable, _, _ = select.select([self.master], [], [], 0.002)
            if readable:
                try:
                    data = os.read(self.master, 4096)
                except OSError:
                    data = b""
                if not stalled:
                    for frame in self.decoder.feed(data):
                        if frame.type in p.HOST_TO_FIRMWARE:
                            self.handle(frame)
            if now - self.last_host_frame > args.host_timeout and not self.heartbeat_lost:
                self.heartbeat_lost = True
                self.model.target = np.zeros(4)
            self.at_limit = self.model.step(now - last)
            last = now
            if stalled:
                continue
            if now >= next_state:
                self.send(p.JOINT_STATE, p.pack(p.JOINT_STATE, int(elapsed * 1e6) & 0xFFFFFFFF, *self.model.q,
                                                *self.model.qdot, self.flags()))
                next_state += 1.0 / args.rate
            if now >= next_heartbeat:
                heartbeat += 1
                self.send(p.HEARTBEAT, p.pack(p.HEARTBEAT, heartbeat & 0xFFFFFFFF))
                next_heartbeat += 0.1
        self.unplug()


def add_firmware_options(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The options every emulated firmware takes (this emulator and ``scara_firmware_sim``): the link, the
    start joints, the seed and the link faults."""
    parser.add_argument("--link", default="/tmp/scara_fw/tty", help="stable path of the emulated serial port")
    parser.add_argument("--start", type=float, nargs=4, default=[0.2, 1.5, 0.05, 0.3], help="start joints")
    parser.add_argument("--corrupt-rate", type=float, default=0.0, help="fraction of frames with a flipped bit")
    parser.add_argument("--drop-rate", type=float, default=0.0, help="fraction of outgoing bytes lost")
    parser.add_argument("--unplug-after", type=float, default=-1.0, help="s after start to unplug (-1: never)")
    parser.add_argument("--unplug-for", type=float, default=1.0)
    parser.add_argument("--stall-after", type=float, default=-1.0, help="s after start to stall (-1: never)")
    parser.add_argument("--stall-for", type=float, default=1.0)
    parser.add_argument("--seed", type=int, default=0)
    return parser


def build_parser() -> argparse.ArgumentParser:
    """The emulator's options."""
    parser = add_firmware_options(argparse.ArgumentParser(prog="scara_firmware_emulator",
                                                          description=__doc__.splitlines()[0]))
    parser.add_argument("--rate", type=float, default=100.0, help="JOINT_STATE rate (Hz)")
    parser.add_argument("--host-timeout", type=float, default=0.25, help="s without host frames before stopping")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the emulator until SIGINT/SIGTERM."""
    args = build_parser().parse_args(argv)
    stop = [False]
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.__setitem__(0, True))
    FirmwareEmulator(args).run(stop)
    return 0


if __name__ == "__main__":
    sys.exit(main())
