"""100,000 random or mutated frames interleaved with valid ones: no exception, >= 99 % of the valid decoded."""
import random
import time

from mavpeer import Wire

from kite_control.mavlink.counters import Counters
from kite_control.mavlink.framing import FrameParser

N_BAD = 100_000


POOL = 2000  # distinct valid frames, sent in turn (packing 150,000 frames would cost more than parsing them)


def damaged(rng: random.Random, frame: bytes) -> bytes:
    kind = rng.randrange(5)
    if kind == 0:  # random bytes, often with start bytes in them
        return rng.randbytes(rng.randrange(1, 80))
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


def run_fuzz(as_datagrams: bool, seed: int, n_bad: int = N_BAD, parser=None):
    """Returns (valid frames sent, valid frames decoded, counters). parser: anything with
    feed(data, end_of_packet=False) -> messages (default: the bridge's FrameParser)."""
    rng = random.Random(seed)
    w = Wire()
    valid = [w.attitude(k) for k in range(POOL)]
    templates = [w.attitude(10_000_000 + k) for k in range(POOL)]  # valid-looking frames to mutate
    c = Counters()
    p = parser or FrameParser(c)
    sent = 0
    got = []
    chunk = bytearray()
    for k in range(n_bad):
        bad = damaged(rng, templates[k % POOL])
        if as_datagrams:
            got += p.feed(bad, end_of_packet=True)
            if k % 2 == 0:
                sent += 1
                got += p.feed(valid[k % POOL], end_of_packet=True)
        else:
            chunk += bad
            if k % 2 == 0:
                sent += 1
                chunk += valid[k % POOL]
            if len(chunk) >= rng.randrange(1, 4096):
                got += p.feed(bytes(chunk))
                chunk.clear()
    got += p.feed(bytes(chunk) + w.heartbeat())  # the next frame settles whatever is pending
    ids = [m.time_boot_ms for m in got if m.get_type() == 'ATTITUDE']
    decoded = [i for i in ids if i < POOL]
    assert all(i < POOL or i >= 10_000_000 for i in ids), 'an ATTITUDE that was never sent'
    return sent, len(decoded), c


def test_fuzz_stream_no_crash_and_valid_frames_get_through():
    t0 = time.monotonic()
    sent, decoded, c = run_fuzz(as_datagrams=False, seed=7)
    ratio = decoded / sent
    print(f'stream: {decoded}/{sent} valid decoded ({ratio:.4%}), {c.as_dict()}, {time.monotonic() - t0:.1f} s')
    assert decoded <= sent
    assert ratio >= 0.99
    assert c.bad_crc > 1000 and c.bad_frames > 1000 and c.unknown_ids > 100 and c.stray_bytes > 10000


def test_fuzz_datagrams_no_crash_and_valid_frames_get_through():
    sent, decoded, c = run_fuzz(as_datagrams=True, seed=11, n_bad=20_000)  # the 100,000 run is the stream one
    assert decoded <= sent
    assert decoded / sent >= 0.99
    assert c.truncated > 500
