"""The resyncing framer: good frames decode, every kind of damage is counted, nothing raises."""
import random
import struct

from mavpeer import Wire

from kite_control.mavlink import mavlink
from kite_control.mavlink.counters import Counters
from kite_control.mavlink.framing import FrameParser


def parser():
    c = Counters()
    return FrameParser(c), c


def test_valid_frames_decode_across_arbitrary_chunking():
    w = Wire()
    stream = b''.join(w.attitude(k) for k in range(50))
    p, c = parser()
    got = []
    rng = random.Random(3)
    i = 0
    while i < len(stream):
        n = rng.randrange(1, 40)
        got += p.feed(stream[i:i + n])
        i += n
    assert [m.time_boot_ms for m in got] == list(range(50))
    assert c.messages_received == 50 and c.bad_crc == 0 and c.bad_frames == 0


def test_stray_bytes_are_counted_and_the_next_frame_still_decodes():
    p, c = parser()
    got = p.feed(b'\x00\x11garbage\x22' + Wire().attitude(7))
    assert [m.time_boot_ms for m in got] == [7]
    assert c.stray_bytes == 10 and c.bad_frames == 1


def test_bad_crc_frame_is_dropped_and_the_frame_after_it_decodes():
    w = Wire()
    bad = bytearray(w.attitude(1))
    bad[-1] ^= 0xFF
    p, c = parser()
    got = p.feed(bytes(bad) + w.attitude(2))
    assert [m.time_boot_ms for m in got] == [2]
    assert c.bad_crc == 1


def test_truncated_frame_inside_a_stream_does_not_swallow_the_next_one():
    w = Wire()
    cut = w.attitude(1)[:15]  # its length byte claims bytes that belong to the next frame
    p, c = parser()
    got = p.feed(cut + w.attitude(2) + w.attitude(3))
    assert [m.time_boot_ms for m in got] == [2, 3]
    assert c.bad_crc + c.bad_frames >= 1


def test_truncated_frame_at_the_end_of_a_datagram_is_counted():
    p, c = parser()
    assert p.feed(Wire().attitude(1)[:20], end_of_packet=True) == []
    assert c.truncated == 1 and c.bad_frames == 1
    assert [m.time_boot_ms for m in p.feed(Wire().attitude(5), end_of_packet=True)] == [5]


def test_unknown_id_is_counted_when_well_framed():
    w = Wire()
    payload = b'\x01\x02\x03\x04'
    msgid = 60000  # not in the dialect
    header = struct.pack('<BBBBBBBHB', 0xFD, len(payload), 0, 0, 0, 1, 1, msgid & 0xFFFF, msgid >> 16)
    frame = header + payload + b'\x00\x00'
    p, c = parser()
    got = p.feed(frame + w.attitude(9))
    assert [m.time_boot_ms for m in got] == [9]
    assert c.unknown_ids == 1


def test_fake_unknown_header_in_garbage_does_not_swallow_a_valid_frame():
    w = Wire()
    fake = bytes([0xFD, 200, 0, 0, 0, 1, 1, 0x60, 0xEA, 0x00])  # claims 200 payload bytes, unknown id
    p, c = parser()
    got = p.feed(fake + w.attitude(4) + bytes(250) + w.attitude(5))
    assert [m.time_boot_ms for m in got] == [4, 5]


def test_mavlink1_frames_decode():
    v1 = mavlink.MAVLink(None, 1, 1)
    frame = bytes(v1.attitude_encode(11, 0, 0, 0, 0, 0, 0).pack(v1, force_mavlink1=True))
    p, _ = parser()
    assert [m.time_boot_ms for m in p.feed(frame)] == [11]


def test_bad_incompat_flags_are_not_a_frame_start():
    w = Wire()
    frame = bytearray(w.attitude(1))
    frame[2] = 0x80
    p, c = parser()
    got = p.feed(bytes(frame) + w.attitude(2))
    assert [m.time_boot_ms for m in got] == [2]
    assert c.bad_frames >= 1
