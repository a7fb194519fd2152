"""100,000 random or mutated frames interleaved with valid ones: no exception, >= 99 % of the valid decoded."""
import random
import time

from mavpeer import Wire

from kite_control.mavlink.counters import Counters
from kite_control.mavlink.framing import FrameParser

N_BAD = 100_000


def damaged(rng: random.Random, frame: bytes) -> bytes:
    kind = rng.randrange(5)
    if kind == 0:  # random bytes, sometimes with start bytes in them
        return bytes(rng.randrange(256) for _ in range(rng.randrange(1, 80)))
    if kind == 1:  # truncated
        return frame[:rng.randrange(1, len(frame))]
    if kind == 2:  # bit flips: bad CRC (or a bad header)
        b = bytearray(frame)
        for _ in range(rng.randrange(1, 4)):
            b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
        return bytes(b)
    if kind == 3:  # unknown message id, checksum not checkable
        b = bytearray(frame)
        b[7], b[8], b[9] = rng.randrange(256), rng.randrange(256), 0x0F
        return bytes(b)
    b = bytearray(frame)  # a lying length byte
    b[1] = rng.randrange(256)
    return bytes(b)


def run_fuzz(as_datagrams: bool, seed: int):
    rng = random.Random(seed)
    w = Wire()
    c = Counters()
    p = FrameParser(c)
    sent, got = [], []
    chunk = bytearray()
    for k in range(N_BAD):
        template = w.attitude(10_000_000 + k)  # a valid-looking frame to mutate
        bad = damaged(rng, template)
        if as_datagrams:
            got += p.feed(bad, end_of_packet=True)
            if k % 2 == 0:
                sent.append(k)
                got += p.feed(w.attitude(k), end_of_packet=True)
        else:
            chunk += bad
            if k % 2 == 0:
                sent.append(k)
                chunk += w.attitude(k)
            if len(chunk) >= rng.randrange(1, 4096):
                got += p.feed(bytes(chunk))
                chunk.clear()
    got += p.feed(bytes(chunk) + w.heartbeat())  # the next frame settles whatever is pending
    decoded = {m.time_boot_ms for m in got if m.get_type() == 'ATTITUDE' and m.time_boot_ms < 10_000_000}
    return sent, decoded, c


def test_fuzz_stream_no_crash_and_valid_frames_get_through():
    t0 = time.monotonic()
    sent, decoded, c = run_fuzz(as_datagrams=False, seed=7)
    assert decoded <= set(sent), 'a decoded frame that was never sent'
    ratio = len(decoded) / len(sent)
    print(f'stream: {len(decoded)}/{len(sent)} valid decoded ({ratio:.4%}), {c.as_dict()}, '
          f'{time.monotonic() - t0:.1f} s')
    assert ratio >= 0.99
    assert c.bad_crc > 1000 and c.bad_frames > 1000 and c.unknown_ids > 100 and c.stray_bytes > 10000


def test_fuzz_datagrams_no_crash_and_valid_frames_get_through():
    sent, decoded, c = run_fuzz(as_datagrams=True, seed=11)
    assert decoded <= set(sent)
    assert len(decoded) / len(sent) >= 0.99
    assert c.truncated > 1000
