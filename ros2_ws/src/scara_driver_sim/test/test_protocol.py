"""The serial protocol: CRC, framing, a decoder that survives any byte stream (property-based fuzzing)."""
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scara_driver_sim import protocol as p

FUZZ = settings(max_examples=300, derandomize=True, deadline=None, database=None)


def valid_stream():
    frames = [p.encode(p.HEARTBEAT, 1, p.pack(p.HEARTBEAT, 7)),
              p.encode(p.JOINT_VELOCITY, 2, p.pack(p.JOINT_VELOCITY, 0.1, -0.2, 0.01, 0.3)),
              p.encode(p.JOINT_STATE, 3, p.pack(p.JOINT_STATE, 1000, 0.2, 1.5, 0.05, 0.3, 0.0, 0.0, 0.0, 0.0, 0)),
              p.encode(p.ESTOP, 4, p.pack(p.ESTOP, 1)),
              p.encode(p.ERROR, 5, p.pack_error(3, "quill overheated"))]
    return frames, b"".join(frames)


def test_crc_check_value_and_frame_layout():
    assert p.crc16(b"123456789") == 0x29B1
    frame = p.encode(p.ESTOP, 0x1234, b"\x01")
    assert frame[:2] == p.SYNC and frame[2] == p.PROTOCOL_VERSION and frame[3] == p.ESTOP
    assert struct.unpack_from("<HH", frame, 4) == (0x1234, 1) and len(frame) == 8 + 1 + 2


def test_round_trip_through_garbage_and_byte_by_byte_feeding():
    frames, stream = valid_stream()
    decoder = p.FrameDecoder()
    received = []
    boundary = len(frames[0])
    for byte in b"\x00\xa5\xff" + stream[:boundary] + b"\xa5\x5a\x07" + stream[boundary:]:
        received += decoder.feed(bytes([byte]))
    assert [f.type for f in received][-4:] == [p.JOINT_VELOCITY, p.JOINT_STATE, p.ESTOP, p.ERROR]
    assert p.unpack(received[-1]) == (3, "quill overheated")
    assert p.unpack(received[-4]) == pytest.approx((0.1, -0.2, 0.01, 0.3))
    assert decoder.stats.dropped_bytes > 0


def test_a_flipped_bit_drops_that_frame_only():
    frames, _ = valid_stream()
    broken = bytearray(frames[1])
    broken[10] ^= 0x04
    decoder = p.FrameDecoder()
    received = decoder.feed(frames[0] + bytes(broken) + frames[2])
    assert [f.type for f in received] == [p.HEARTBEAT, p.JOINT_STATE]
    assert decoder.stats.crc_errors == 1


def test_malformed_payloads_are_refused():
    with pytest.raises(p.MalformedPayload):
        p.unpack(p.Frame(p.JOINT_VELOCITY, 0, b"\x00" * 12))
    with pytest.raises(p.MalformedPayload):
        p.unpack(p.Frame(0x77, 0, b""))
    with pytest.raises(p.MalformedPayload):
        p.unpack(p.Frame(p.ERROR, 0, b"\x01\x00\x09abc"))
    with pytest.raises(ValueError):
        p.encode(p.ERROR, 0, b"x" * (p.MAX_PAYLOAD + 1))


@FUZZ
@given(st.binary(max_size=2000))
def test_random_bytes_never_crash_the_decoder_or_yield_a_command(data):
    decoder = p.FrameDecoder()
    frames = decoder.feed(data) + decoder.feed(data[::-1])
    for frame in frames:
        encoded = p.encode(frame.type, frame.sequence, frame.payload)
        assert encoded in data or encoded in data[::-1], "a frame (a command, perhaps) made up from noise"
    for frame in frames:
        try:
            p.unpack(frame)
        except p.MalformedPayload:
            pass


@FUZZ
@given(st.lists(st.tuples(st.integers(0, 2000), st.integers(0, 255)), max_size=12),
       st.lists(st.integers(0, 2000), max_size=6), st.integers(1, 64))
def test_mutated_streams_only_ever_yield_frames_that_were_sent(flips, deletions, chunk):
    frames, stream = valid_stream()
    data = bytearray(stream * 3)
    for position, value in flips:
        data[position % len(data)] = value
    for position in deletions:
        if data:
            del data[position % len(data)]
    decoder = p.FrameDecoder()
    received = []
    for start in range(0, len(data), chunk):
        received += decoder.feed(bytes(data[start:start + chunk]))
    sent = {p.FrameDecoder().feed(frame)[0] for frame in frames}
    assert set(received) <= sent
