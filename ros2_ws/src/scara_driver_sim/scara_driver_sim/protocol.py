"""The SCARA serial wire protocol (``docs/serial_protocol.md``): framing, CRC, messages, a streaming decoder.

Frame, little-endian: ``A5 5A | version u8 | type u8 | sequence u16 | length u16 | payload | crc u16`` with
CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) over version..payload. The decoder takes any byte stream
(noise, cut frames, bit flips) and returns only frames whose length, version and CRC are right; it never
raises on input, and it counts what it threw away.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field

from ibvs_core.errors import IbvsInputError

SYNC = b"\xa5\x5a"
PROTOCOL_VERSION = 1
HEADER = struct.Struct("<2sBBHH")
CRC = struct.Struct("<H")
MAX_PAYLOAD = 64
JOINTS = 4

HELLO, HELLO_ACK, HEARTBEAT = 0x01, 0x02, 0x03
JOINT_VELOCITY, JOINT_STATE = 0x10, 0x11
ESTOP, GRIPPER, HOME = 0x20, 0x21, 0x22
ERROR = 0x30
MESSAGE_NAMES = {HELLO: "HELLO", HELLO_ACK: "HELLO_ACK", HEARTBEAT: "HEARTBEAT", JOINT_VELOCITY: "JOINT_VELOCITY",
                 JOINT_STATE: "JOINT_STATE", ESTOP: "ESTOP", GRIPPER: "GRIPPER", HOME: "HOME", ERROR: "ERROR"}
HOST_TO_FIRMWARE = {HELLO, HEARTBEAT, JOINT_VELOCITY, ESTOP, GRIPPER, HOME}
FIRMWARE_TO_HOST = {HELLO_ACK, HEARTBEAT, JOINT_STATE, ERROR}

FLAG_ESTOP, FLAG_HEARTBEAT_LOST, FLAG_SUCTION, FLAG_PART_HELD, FLAG_AT_LIMIT = 1, 2, 4, 8, 16
FLAG_HOMING, FLAG_HOMED = 32, 64

_PAYLOADS = {HELLO: struct.Struct("<BB"), HELLO_ACK: struct.Struct("<BBH16s"), HEARTBEAT: struct.Struct("<I"),
             JOINT_VELOCITY: struct.Struct("<4f"), JOINT_STATE: struct.Struct("<I4f4fB"), ESTOP: struct.Struct("<B"),
             GRIPPER: struct.Struct("<B"), HOME: struct.Struct("<B")}


def crc16(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE of ``data`` (check value of b"123456789" is 0x29B1)."""
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


@dataclass(frozen=True)
class Frame:
    """One checked frame: type, sequence number and raw payload."""

    type: int
    sequence: int
    payload: bytes

    @property
    def name(self) -> str:
        """The message type's name."""
        return MESSAGE_NAMES.get(self.type, f"0x{self.type:02x}")


def encode(message_type: int, sequence: int, payload: bytes) -> bytes:
    """A complete frame."""
    if len(payload) > MAX_PAYLOAD:
        raise MalformedPayload(f"payload of {len(payload)} bytes exceeds {MAX_PAYLOAD}")
    body = HEADER.pack(SYNC, PROTOCOL_VERSION, message_type, sequence & 0xFFFF, len(payload))[2:] + payload
    return SYNC + body + CRC.pack(crc16(body))


def pack(message_type: int, *values) -> bytes:
    """The payload of a fixed-layout message (``ERROR`` has its own :func:`pack_error`)."""
    return _PAYLOADS[message_type].pack(*values)


def pack_error(code: int, text: str) -> bytes:
    """ERROR payload: code u16, length u8, ASCII text."""
    data = text.encode("ascii", "replace")[:MAX_PAYLOAD - 3]
    return struct.pack("<HB", code, len(data)) + data


class MalformedPayload(IbvsInputError):
    """A checked frame whose payload does not fit its type, or a payload too long for a frame."""


def unpack(frame: Frame) -> tuple:
    """The values of a frame's payload (MalformedPayload when the size is wrong or the type unknown)."""
    if frame.type == ERROR:
        if len(frame.payload) < 3 or len(frame.payload) != 3 + frame.payload[2]:
            raise MalformedPayload(f"ERROR payload of {len(frame.payload)} bytes")
        code, = struct.unpack_from("<H", frame.payload)
        return code, frame.payload[3:].decode("ascii", "replace")
    layout = _PAYLOADS.get(frame.type)
    if layout is None or len(frame.payload) != layout.size:
        raise MalformedPayload(f"{frame.name} payload of {len(frame.payload)} bytes")
    return layout.unpack(frame.payload)


@dataclass
class DecoderStats:
    """What the decoder threw away."""

    frames: int = 0
    crc_errors: int = 0
    bad_headers: int = 0
    dropped_bytes: int = 0


@dataclass
class FrameDecoder:
    """Streaming decoder: feed bytes as they come, get the checked frames out."""

    stats: DecoderStats = field(default_factory=DecoderStats)
    _buffer: bytearray = field(default_factory=bytearray)

    def feed(self, data: bytes) -> list[Frame]:
        """Frames completed by ``data`` (bytes before a sync, and bad frames, are dropped and counted)."""
        self._buffer += data
        frames = []
        while True:
            start = self._buffer.find(SYNC)
            if start < 0:
                keep = 1 if self._buffer[-1:] == SYNC[:1] else 0
                self.stats.dropped_bytes += len(self._buffer) - keep
                del self._buffer[:len(self._buffer) - keep]
                return frames
            if start:
                self.stats.dropped_bytes += start
                del self._buffer[:start]
            if len(self._buffer) < HEADER.size:
                return frames
            _, version, message_type, sequence, length = HEADER.unpack_from(self._buffer)
            if version != PROTOCOL_VERSION or length > MAX_PAYLOAD:
                self._skip_sync(bad_header=True)
                continue
            end = HEADER.size + length + CRC.size
            if len(self._buffer) < end:
                return frames
            body = bytes(self._buffer[2:HEADER.size + length])
            received, = CRC.unpack_from(self._buffer, HEADER.size + length)
            if received != crc16(body):
                self._skip_sync(bad_header=False)
                continue
            frames.append(Frame(message_type, sequence, bytes(self._buffer[HEADER.size:HEADER.size + length])))
            self.stats.frames += 1
            del self._buffer[:end]

    def _skip_sync(self, bad_header: bool) -> None:
        if bad_header:
            self.stats.bad_headers += 1
        else:
            self.stats.crc_errors += 1
        self.stats.dropped_bytes += 1
        del self._buffer[:1]
