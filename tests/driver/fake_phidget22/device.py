"""The AdvancedServo 1061 as a process of its own (python device.py SOCKET LOG): it takes the servo commands
the fake library sends (bench.Remote) and runs each channel's failsafe timer as the board would, so the
timer outlives the driver process. Every change is a JSON line in LOG with its time.monotonic() (one clock
for every process on the machine): target (the pulse on the wire, null when disengaged), engaged,
enable_failsafe, failsafe (the timer ran out: the channel disengages, no pulses).
"""
from __future__ import annotations

import json
import os
import select
import signal
import socket
import sys
import time


def main(sock_path: str, log_path: str) -> int:
    if os.path.exists(sock_path):
        os.unlink(sock_path)
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sock.bind(sock_path)
    log = open(log_path, 'a', buffering=1, encoding='utf-8')
    channels = {}          # (serial, channel) -> {'failsafe_ms', 'deadline', 'tripped', 'engaged', 'pulse'}
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))

    def note(key, what, value, t):
        log.write(json.dumps({'t': t, 'serial': key[0], 'channel': key[1], 'what': what, 'value': value}) + '\n')

    log.write(json.dumps({'t': time.monotonic(), 'what': 'ready'}) + '\n')
    while True:
        ready, _, _ = select.select([sock], [], [], 0.001)
        now = time.monotonic()
        if ready:
            msg = json.loads(sock.recv(4096))
            key = (msg['serial'], msg['channel'])
            ch = channels.setdefault(key, {'failsafe_ms': None, 'deadline': 0.0, 'tripped': False})
            what, value = msg['what'], msg['value']
            if what == 'close':
                ch.update(failsafe_ms=None, tripped=False)
            elif not ch['tripped']:
                if what == 'enable_failsafe':
                    ch['failsafe_ms'] = value
                if what in ('enable_failsafe', 'reset', 'engaged') and ch['failsafe_ms'] is not None:
                    ch['deadline'], ch['last_reset'] = now + ch['failsafe_ms'] / 1000.0, now
                if what != 'reset':
                    note(key, what, value, now)
        for key, ch in channels.items():
            if ch['failsafe_ms'] is not None and not ch['tripped'] and now >= ch['deadline']:
                ch['tripped'] = True
                note(key, 'failsafe', {'failsafe_ms': ch['failsafe_ms'], 'last_reset': ch.get('last_reset')}, now)
                note(key, 'target', None, now)     # disengaged: no pulse on the wire


if __name__ == '__main__':
    raise SystemExit(main(sys.argv[1], sys.argv[2]))
