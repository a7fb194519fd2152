"""A DriverCore on a hand-made clock with a small motor behind a recording backend (tests of the field-day
parts: jogs, the polarity check, the cable reference, the frame watchdog's reaction).

The motor: the main drive's voltage (from the written pulse) spins it with i = (V - K_e w) / R (eq 3.24) and
J w' = K_t i - b w (eq 3.23, no load); the encoder counts k_counts per rad. Wiring faults of the prototype
are flags: the drive turning the other way, the encoder or the main 1122 reversed, S1 and S2 swapped.
"""
from __future__ import annotations

import math
import random

from test_phidget_backend import Clock  # noqa: E402 (tests/driver on the path)

from kite_model.phidgets import COUNTS_PER_REV, ratio_from_1122_current, sensor_v_from_1135_voltage
from kite_model.rc_pulse import voltage_from_pulse
from kite_winch_driver.backends.base import Backend
from kite_winch_driver.core import DriverCore
from kite_winch_driver.safety import SafetySettings

R, KE, J, B = 0.177, 0.0491, 0.00067, 0.00027   # Table 5.2, eq 9.4
BATTERY_V = 24.0


class RecordingBackend(Backend):
    name = 'recording'

    def __init__(self):
        super().__init__()
        self.writes = []
        self.engaged = False

    def configure(self, settings, sink, node=None):
        self.sink = sink

    def activate(self):
        self.engaged = True

    def write(self, main_pulse_us, storage_pulse_us):
        self.writes.append((main_pulse_us, storage_pulse_us))

    def go_safe(self):
        self.writes.append((1500.0, 1500.0))

    def close(self):
        self.engaged = False


class CoreRig:
    def __init__(self, settings: SafetySettings = SafetySettings(), drive_reversed=False, encoder_reversed=False,
                 current_reversed=False, swapped=False, free=True, noise_a=0.1):
        self.clock, self.backend = Clock(), RecordingBackend()
        self.clock.t = 100.0
        self.core = DriverCore(self.backend, settings, clock=self.clock)
        self.flags = dict(drive=drive_reversed, encoder=encoder_reversed, current=current_reversed, swapped=swapped)
        self.free = free                       # False: the capstan is held (a locked drum)
        self.w = self.angle = 0.0
        self.raw = 1000                         # device counts (an arbitrary start)
        self.rng = random.Random(5)
        self.noise_a = noise_a
        self.results = []
        self.core.activate()
        self.seq = 0

    def _volts(self):
        main_us, storage_us = self.backend.writes[-1] if self.backend.writes else (1500.0, 1500.0)
        if self.flags['swapped']:
            main_us, storage_us = storage_us, main_us
        v = voltage_from_pulse(main_us, BATTERY_V)
        return -v if self.flags['drive'] else v, voltage_from_pulse(storage_us, BATTERY_V)

    def step(self, dt=0.004):
        v, vs = self._volts()
        i = (v - KE * self.w) / R
        if self.free:
            self.w += dt * (KE * i - B * self.w) / J * min(1.0, 1.0)
            self.w = max(min(self.w, 600.0), -600.0)
        else:
            self.w = 0.0
        self.angle += self.w * dt
        return i, vs / 0.4615 if abs(vs) > 0 else 0.0

    def run(self, duration_s, commands=None):
        """Advance: readings every 8 ms, frames every 20 ms; commands(t) -> (main_v, storage_v, arm) or None."""
        n_end = int(round(duration_s / 0.004))
        for n in range(n_end):
            self.clock.t += 0.004
            i, i_s = self.step()
            if n % 2 == 0:
                raw = int(self.angle * COUNTS_PER_REV / (2 * math.pi))
                raw = -raw if self.flags['encoder'] else raw
                if raw != self.raw:
                    self.core.on_encoder(raw, raw - self.raw, 8.0, self.clock.t)
                    self.raw = raw
                main_i = -i if self.flags['current'] else i      # (swapped: only the pulses, not the sensors)
                self.core.on_analog(ratio_from_1122_current(main_i + self.rng.gauss(0, self.noise_a)),
                                    ratio_from_1122_current(i_s + self.rng.gauss(0, self.noise_a)),
                                    sensor_v_from_1135_voltage(BATTERY_V))
            if n % 5 == 0:
                cmd = commands(self.clock.t) if commands else None
                if cmd is not None:
                    self.seq += 1
                    self.last_refusal = self.core.command(cmd[0], cmd[1], cmd[2], self.seq)
                self.core.frame()
        return self

    def jog(self, req, extra_s=0.2):
        from kite_winch_driver.jog import LEAD_S, RUNOUT_S
        why = self.core.start_jog(req, self.results.append)
        if why:
            return why
        self.run(LEAD_S + req.duration_s + RUNOUT_S + extra_s)
        return self.results[-1]
