"""The fake phidget22 in a driver process of its own (a test starts `winch_driver` with
phidget_library:=fake_phidget22 and tests/driver on PYTHONPATH).

FAKE_PHIDGET22_BENCH=1: the prototype's three boards are plugged in at import, and once the analog inputs
are open a thread gives the readings of a winch at rest on the bench (125 Hz: 0 A with 0.1 A of noise on
both 1122s, 24 V on the 1135, the encoder still).
FAKE_PHIDGET22_FAILSAFE=unsupported: the servo board refuses enableFailsafe (EPHIDGET_UNSUPPORTED, 20).
FAKE_PHIDGET22_DEVICE=<path>: every servo command (target, engaged, enableFailsafe, resetFailsafe, close)
is also sent as a datagram to the device process at <path> (device.py), which runs the failsafe timer
outside this process: a SIGKILL of the driver leaves it running, as a USB board would.
"""
from __future__ import annotations

import json
import os
import random
import socket
import threading
import time


class Remote:
    def __init__(self, path: str):
        self.path = path
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)

    def send(self, ch, what, value) -> None:
        msg = {'serial': ch._serial, 'channel': ch._channel, 'what': what, 'value': value, 't': time.monotonic()}
        try:
            self.sock.sendto(json.dumps(msg).encode(), self.path)
        except OSError:
            pass


def _readings(world) -> None:
    from fake_phidget22 import Encoder, VoltageInput, VoltageRatioInput
    rng = random.Random(11)
    while True:
        time.sleep(0.008)
        main = world.channel(VoltageRatioInput, 84416, 0)
        storage = world.channel(VoltageRatioInput, 84416, 1)
        battery = world.channel(VoltageInput, 84416, 2)
        if world.channel(Encoder, 54757, 0) is None or None in (main, storage, battery):
            continue
        try:
            storage.fire(0.5 + 0.0132 * rng.gauss(0.0, 0.1))
            battery.fire(2.5 + 0.0681 * 24.0)
            main.fire(0.5 + 0.0132 * rng.gauss(0.0, 0.1))
        except Exception:  # a channel closed between the look and the fire
            pass


def install(world) -> None:
    if os.environ.get('FAKE_PHIDGET22_DEVICE'):
        world.remote = Remote(os.environ['FAKE_PHIDGET22_DEVICE'])
    world.failsafe_unsupported = os.environ.get('FAKE_PHIDGET22_FAILSAFE') == 'unsupported'
    if os.environ.get('FAKE_PHIDGET22_BENCH'):
        world.plug_prototype()
        threading.Thread(target=_readings, args=(world,), name='fake-phidget-bench', daemon=True).start()
