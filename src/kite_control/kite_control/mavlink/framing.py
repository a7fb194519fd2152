"""Find MAVLink frames in a damaged byte stream and decode them with pymavlink (plain Python).

pymavlink's own robust parser trusts a frame's length byte: after a bad checksum it has already
swallowed `length` bytes, often the valid frame that followed. Here a failed frame gives up only its
start byte and the search for the next start byte resumes inside it, as a C MAVLink parser re-syncing
on a serial line would, so valid frames behind garbage still decode. An unknown id cannot be checked
(its CRC_EXTRA is unknown), so it is trusted only if the next frame starts right after it.
With signing on (a SignatureCheck given), a frame whose CRC is good is then checked for its
signature; an unsigned, wrongly signed or replayed one is dropped whole and counted.
"""
from __future__ import annotations

import re
from typing import List, Optional

from kite_control.mavlink import mavlink
from kite_control.mavlink.counters import Counters
from kite_control.mavlink.signing import SignatureCheck

_STX = re.compile(b'[\xfd\xfe]')
_V2, _V1 = mavlink.PROTOCOL_MARKER_V2, mavlink.PROTOCOL_MARKER_V1
_SIGNED = mavlink.MAVLINK_IFLAG_SIGNED
_MAX_BUFFER = 1 << 16  # a stream that never yields a frame is not allowed to grow without bound
# longest payload of each known id (MAVLink 2 may send fewer bytes, never more): a cheap test before the CRC
_MAX_LEN = {msgid: cls.unpacker.size for msgid, cls in mavlink.mavlink_map.items()}


_REFUSAL_COUNTER = {'unsigned': 'unsigned_refused', 'bad signature': 'bad_signature', 'replayed': 'replayed'}


class FrameParser:
    def __init__(self, counters: Counters, signature: Optional[SignatureCheck] = None):
        self.counters = counters
        self.signature = signature
        self._mav = mavlink.MAVLink(None)
        self._buf = bytearray()

    def feed(self, data: bytes, end_of_packet: bool = False) -> List[mavlink.MAVLink_message]:
        """Decode every complete frame in buffer+data. end_of_packet: a datagram ended (frames never span
        datagrams), so an incomplete frame left over is truncated and dropped."""
        c = self.counters
        c.bytes_received += len(data)
        buf = self._buf
        buf += data
        out: List[mavlink.MAVLink_message] = []
        pos, n = 0, len(buf)
        while pos < n:
            m = _STX.search(buf, pos)
            if m is None:
                self._stray(n - pos)
                pos = n
                break
            i = m.start()
            if i > pos:
                self._stray(i - pos)
            after = self._frame_at(buf, i, end_of_packet, out)
            if after is None:
                break  # wait for the rest of the frame
            pos = after
        if end_of_packet and pos < n:
            c.bad_frames += 1
            c.truncated += 1
            pos = n
        del buf[:pos]
        if len(buf) > _MAX_BUFFER:
            self._stray(len(buf))
            buf.clear()
        return out

    def _frame_at(self, buf: bytearray, i: int, end_of_packet: bool,
                  out: List[mavlink.MAVLink_message]) -> Optional[int]:
        """Where the search goes on after the start byte at i (i + 1: no frame there); None: bytes missing."""
        c, n = self.counters, len(buf)
        v2 = buf[i] == _V2
        header = 10 if v2 else 6
        if n - i < header:
            return None
        if v2 and buf[i + 2] & ~_SIGNED:
            c.bad_frames += 1  # incompat flags this MAVLink does not know: not a frame start
            return i + 1
        msgid = (buf[i + 7] | buf[i + 8] << 8 | buf[i + 9] << 16) if v2 else buf[i + 5]
        known = msgid in _MAX_LEN
        if known and buf[i + 1] > _MAX_LEN[msgid]:
            c.bad_frames += 1  # longer than its id allows: damaged header or not a frame at all
            return i + 1
        signature = mavlink.MAVLINK_SIGNATURE_BLOCK_LEN if v2 and buf[i + 2] & _SIGNED else 0
        total = header + buf[i + 1] + 2 + signature
        if n - i < total:
            return None
        if not known:
            return self._unknown_id(buf, i, i + total, end_of_packet)
        return self._decode(buf, i, total, out)

    def _unknown_id(self, buf: bytearray, i: int, end: int, end_of_packet: bool) -> Optional[int]:
        """A frame of an id without CRC_EXTRA: trusted only if the next frame starts right after it."""
        c, n = self.counters, len(buf)
        if end == n and not end_of_packet:
            return None  # decide when the next byte shows whether a frame follows
        if end == n or buf[end] in (_V1, _V2):
            if not self._refused(buf[i:end]):
                c.unknown_ids += 1
                c.messages_received += 1
            return end
        c.bad_frames += 1
        return i + 1

    def _decode(self, buf: bytearray, i: int, total: int, out: List[mavlink.MAVLink_message]) -> int:
        c = self.counters
        try:
            msg = self._mav.decode(bytearray(buf[i:i + total]))
        except mavlink.MAVError as exc:
            if 'CRC' in exc.message:
                c.bad_crc += 1
            else:
                c.bad_frames += 1
            return i + 1
        except Exception:  # noqa: BLE001 - a payload pymavlink cannot unpack must not stop the reader
            c.bad_frames += 1
            return i + 1
        if self._refused(buf[i:i + total]):
            return i + total  # a whole, well-formed frame: skipped, not searched for frames inside
        c.messages_received += 1
        out.append(msg)
        return i + total

    def _refused(self, frame: bytearray) -> bool:
        """Signing on: True (and counted) if the frame's signature is missing, wrong or replayed."""
        if self.signature is None:
            return False
        reason = self.signature.check(bytes(frame))
        if reason is None:
            return False
        counter = _REFUSAL_COUNTER[reason]
        setattr(self.counters, counter, getattr(self.counters, counter) + 1)
        return True

    def _stray(self, nbytes: int) -> None:
        self.counters.stray_bytes += nbytes
        self.counters.bad_frames += 1
