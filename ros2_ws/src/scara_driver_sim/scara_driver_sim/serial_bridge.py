"""Host side of the serial protocol over pyserial: connect, handshake, heartbeat, reconnect (no rclpy).

States: ``DISCONNECTED`` (port closed; reopened every ``reconnect_period``), ``HANDSHAKE`` (HELLO sent
until a HELLO_ACK of the same protocol version), ``READY`` (joint states flowing), ``STALLED`` (no valid
frame from the firmware for ``firmware_timeout``; the firmware stops the robot on its side when it stops
hearing the host, see the protocol page) and ``REFUSED`` (the firmware reported an incompatible
protocol). A read or write error (unplugged adapter) closes the port and starts over.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import serial

from scara_driver_sim import protocol as p

DISCONNECTED, HANDSHAKE, READY, STALLED, REFUSED = "DISCONNECTED", "HANDSHAKE", "READY", "STALLED", "REFUSED"
HELLO_PERIOD = 0.2


@dataclass
class FirmwareState:
    """The latest JOINT_STATE."""

    firmware_time_s: float
    position: np.ndarray
    velocity: np.ndarray
    flags: int

    def flag(self, bit: int) -> bool:
        """Whether a flag bit is set."""
        return bool(self.flags & bit)


@dataclass
class BridgeCounters:
    """Link health for /diagnostics."""

    reconnects: int = 0
    disconnects: int = 0
    stalls: int = 0
    firmware_heartbeat_losses: int = 0
    malformed: int = 0
    firmware_errors: int = 0
    last_error: str = ""
    sent_commands: int = 0


@dataclass
class SerialBridge:
    """Talks to the firmware on ``port``; call :meth:`poll` often (it never blocks)."""

    port: str
    baud: int = 115200
    heartbeat_period: float = 0.1
    firmware_timeout: float = 0.3
    reconnect_period: float = 0.5
    state: str = DISCONNECTED
    firmware_version: int | None = None
    latest: FirmwareState | None = None
    counters: BridgeCounters = field(default_factory=BridgeCounters)
    decoder: p.FrameDecoder = field(default_factory=p.FrameDecoder)
    _serial: serial.Serial | None = None
    _sequence: int = 0
    _last_open_attempt: float = -1e9
    _last_hello: float = -1e9
    _last_heartbeat: float = -1e9
    _last_frame: float = 0.0
    _heartbeat_lost: bool = False

    def poll(self, now: float) -> list[FirmwareState]:
        """Read what arrived, keep the link alive; returns the joint states received."""
        if self._serial is None:
            if now - self._last_open_attempt >= self.reconnect_period:
                self._open(now)
            return []
        try:
            waiting = self._serial.in_waiting
            data = self._serial.read(waiting) if waiting else b""
        except (serial.SerialException, OSError) as exc:
            self._close(f"read failed: {exc}")
            return []
        states = [s for s in (self._handle(frame, now) for frame in self.decoder.feed(data)) if s is not None]
        if self.state == HANDSHAKE and now - self._last_hello >= HELLO_PERIOD:
            self._send(p.HELLO, p.pack(p.HELLO, p.PROTOCOL_VERSION, p.JOINTS))
            self._last_hello = now
        if self.state in (READY, STALLED) and now - self._last_heartbeat >= self.heartbeat_period:
            self._send(p.HEARTBEAT, p.pack(p.HEARTBEAT, int(now * 1000) & 0xFFFFFFFF))
            self._last_heartbeat = now
        if self.state == READY and now - self._last_frame > self.firmware_timeout:
            self.state = STALLED
            self.counters.stalls += 1
        return states

    @property
    def ready(self) -> bool:
        """True while joint states flow from a compatible firmware."""
        return self.state == READY

    def send_velocity(self, velocity: np.ndarray) -> None:
        """One velocity set-point (the firmware holds it until the next)."""
        if self.state in (READY, STALLED):
            self._send(p.JOINT_VELOCITY, p.pack(p.JOINT_VELOCITY, *(float(v) for v in velocity)))
            self.counters.sent_commands += 1

    def send_estop(self, engaged: bool) -> None:
        """Engage or release the firmware's e-stop."""
        self._send(p.ESTOP, p.pack(p.ESTOP, int(engaged)))

    def send_gripper(self, on: bool) -> None:
        """Suction on or off."""
        self._send(p.GRIPPER, p.pack(p.GRIPPER, int(on)))

    def close(self) -> None:
        """Close the port (a zero velocity first, when the link is up)."""
        if self._serial is not None:
            self.send_velocity(np.zeros(p.JOINTS))
            self._close("closed by the host", count=False)

    def _open(self, now: float) -> None:
        self._last_open_attempt = now
        try:
            self._serial = serial.Serial(self.port, self.baud, timeout=0, write_timeout=0.05)
        except (serial.SerialException, OSError, ValueError) as exc:
            self.counters.last_error = f"cannot open {self.port}: {exc}"
            return
        self.counters.reconnects += 1
        self.decoder = p.FrameDecoder()
        self.state, self._last_frame, self._last_hello = HANDSHAKE, now, -1e9

    def _close(self, reason: str, count: bool = True) -> None:
        try:
            self._serial.close()
        except (serial.SerialException, OSError):
            pass
        self._serial = None
        self.state = DISCONNECTED
        self.counters.last_error = reason
        if count:
            self.counters.disconnects += 1

    def _send(self, message_type: int, payload: bytes) -> None:
        if self._serial is None:
            return
        try:
            self._serial.write(p.encode(message_type, self._sequence, payload))
        except (serial.SerialException, OSError) as exc:
            self._close(f"write failed: {exc}")
        self._sequence = (self._sequence + 1) & 0xFFFF

    def _handle(self, frame: p.Frame, now: float) -> FirmwareState | None:
        if frame.type not in p.FIRMWARE_TO_HOST:
            return None
        try:
            values = p.unpack(frame)
        except p.MalformedPayload as exc:
            self.counters.malformed += 1
            self.counters.last_error = str(exc)
            return None
        self._last_frame = now
        if self.state == STALLED:
            self.state = READY
        if frame.type == p.ERROR:
            self.counters.firmware_errors += 1
            self.counters.last_error = f"firmware error {values[0]}: {values[1]}"
            if self.state == HANDSHAKE and values[0] == 1:
                self.state = REFUSED
            return None
        if frame.type == p.HELLO_ACK:
            if self.state == HANDSHAKE and values[0] == p.PROTOCOL_VERSION and values[1] == p.JOINTS:
                self.state, self.firmware_version = READY, values[2]
            return None
        if frame.type != p.JOINT_STATE or self.state != READY:
            return None
        state = FirmwareState(values[0] * 1e-6, np.array(values[1:5]), np.array(values[5:9]), values[9])
        lost = state.flag(p.FLAG_HEARTBEAT_LOST)
        if lost and not self._heartbeat_lost:
            self.counters.firmware_heartbeat_losses += 1
        self._heartbeat_lost = lost
        self.latest = state
        return state
