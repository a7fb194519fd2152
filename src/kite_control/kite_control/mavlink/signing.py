"""MAVLink 2 message signing (plain Python): the shared key, the check of every incoming frame, and
the signing of outgoing ones.

The signature (MAVLink 2 spec, "Message signing") is 13 bytes after the CRC: link id, a 48-bit
timestamp in 10 us units since 1 Jan 2015 GMT, and the first 6 bytes of SHA-256(key + the frame up
to and including the timestamp). A frame is accepted when the signature matches and its timestamp
is newer than the last one of its stream (link id, system, component), or, for a stream not seen
yet, not more than one minute behind our own timestamp; anything else (unsigned, MAVLink 1, a
wrong key, a replayed frame) is refused and counted.

pymavlink's own check records a stream's timestamp before it compares the signature, so one forged
frame with a far-future timestamp would lock the real autopilot out; here the signature is checked
first and only a valid frame moves the stream on.
"""
from __future__ import annotations

import hashlib
import hmac
import os
import re
import stat
import struct
import time
from typing import Callable, Dict, Optional, Tuple

from kite_control.mavlink import mavlink

EPOCH_2015_S = 1420070400
NEW_STREAM_WINDOW = 60 * 100_000  # one minute, in signature timestamp units (10 us)
_SIG_LEN = mavlink.MAVLINK_SIGNATURE_BLOCK_LEN


def timestamp_now(wall_s: float) -> int:
    """The signature timestamp for a wall-clock time (10 us units since 2015-01-01T00:00Z)."""
    return int((max(wall_s, EPOCH_2015_S) - EPOCH_2015_S) * 100_000)


def load_key(path: str) -> Tuple[bytes, str]:
    """(32-byte key, warning or '') from a key file: 64 hex digits (the key itself), or a passphrase on
    one line, whose SHA-256 is the key (as MAVProxy's `signing setup` and Mission Planner make it).
    Raises ValueError naming the file and what is wrong."""
    try:
        with open(path, 'rb') as f:
            raw = f.read(4097)
        mode = os.stat(path).st_mode
    except OSError as exc:
        raise ValueError(f"signing_key_file '{path}': cannot read: {exc.strerror}") from None
    try:
        text = raw.decode('utf-8').strip()
    except UnicodeDecodeError:
        raise ValueError(f"signing_key_file '{path}': not text: expected 64 hex digits or a passphrase") from None
    if not text or len(raw) > 4096 or '\n' in text:
        raise ValueError(f"signing_key_file '{path}': expected one line, 64 hex digits or a passphrase"
                         f"{' (the file is empty)' if not text else ''}")
    key = bytes.fromhex(text) if re.fullmatch(r'[0-9a-fA-F]{64}', text) else hashlib.sha256(text.encode()).digest()
    warning = ''
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        warning = f"signing_key_file '{path}' is readable by others (mode {stat.S_IMODE(mode):o}): chmod 600 it"
    return key, warning


def sign_outgoing(mav, key: bytes, link_id: int, wall: Callable[[], float] = time.time) -> None:
    """Make the pymavlink encoder `mav` sign every frame it packs (MAVLink 2 only)."""
    mav.signing.secret_key = key
    mav.signing.link_id = link_id
    mav.signing.sign_outgoing = True
    mav.signing.timestamp = timestamp_now(wall())


def refresh_timestamp(mav, wall: Callable[[], float] = time.time) -> None:
    """Before a send: the signing timestamp never falls behind the clock (pymavlink adds 1 per frame)."""
    if mav.signing.sign_outgoing:
        mav.signing.timestamp = max(mav.signing.timestamp, timestamp_now(wall()))


class SignatureCheck:
    """The check of incoming frames; check() returns None (accepted) or the reason for refusal, one of
    REASONS."""

    REASONS = ('unsigned', 'bad signature', 'replayed')

    def __init__(self, key: bytes, wall: Callable[[], float] = time.time):
        if len(key) != 32:
            raise ValueError(f'a MAVLink signing key has 32 bytes, not {len(key)}')
        self._key = key
        self._wall = wall
        self._streams: Dict[Tuple[int, int, int], int] = {}
        self.timestamp = timestamp_now(wall())
        self.accepted = 0

    def check(self, frame: bytes) -> Optional[str]:
        """frame: one whole MAVLink frame, CRC already verified."""
        if frame[0] != mavlink.PROTOCOL_MARKER_V2 or not frame[2] & mavlink.MAVLINK_IFLAG_SIGNED:
            return 'unsigned'
        if len(frame) < 12 + _SIG_LEN:
            return 'bad signature'
        digest = hashlib.sha256(self._key + frame[:-6]).digest()[:6]
        if not hmac.compare_digest(digest, frame[-6:]):
            return 'bad signature'
        link_id = frame[-_SIG_LEN]
        low, high = struct.unpack('<IH', frame[-12:-6])
        stamp = low | high << 32
        stream = (link_id, frame[5], frame[6])
        self.timestamp = max(self.timestamp, timestamp_now(self._wall()))
        last = self._streams.get(stream)
        if (last is not None and stamp <= last) or (last is None and stamp + NEW_STREAM_WINDOW < self.timestamp):
            return 'replayed'
        self._streams[stream] = stamp
        self.timestamp = max(self.timestamp, stamp)
        self.accepted += 1
        return None
