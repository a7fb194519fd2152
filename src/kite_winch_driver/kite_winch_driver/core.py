"""The driver core: a backend joined to the safety state machine on one clock (plain Python).

The node (or a test) feeds commands and calls frame() every servo frame; sensor readings arrive from
the backend as a SensorSink, possibly on the backend's threads, so every entry point takes the lock.
A new fault drives the outputs neutral at once (not at the next frame) and is reported through
on_fault; each encoder event is reported through on_sensors for /winch/sensors.
"""
from __future__ import annotations

import threading
import time
from dataclasses import replace
from typing import Callable, Optional, Tuple

from kite_winch_driver.backends.base import Backend
from kite_winch_driver.safety import Outputs, Readings, Safety, SafetySettings


class DriverCore:
    def __init__(self, backend: Backend, settings: SafetySettings = SafetySettings(),
                 clock: Callable[[], float] = time.monotonic,
                 on_fault: Callable[[int, str], None] = lambda bit, cause: None,
                 on_sensors: Callable[[Readings, Outputs], None] = lambda readings, outputs: None,
                 on_log: Callable[[str], None] = lambda line: None):
        self.backend = backend
        self.safety = Safety(settings)
        self.clock = clock
        self.on_fault, self.on_sensors, self.on_log = on_fault, on_sensors, on_log
        self.lock = threading.RLock()
        self.frames = 0

    # ---- SensorSink (backend threads) ------------------------------------------------------
    def on_encoder(self, position: int, position_change: int, time_change_ms: float, event_time_s: float) -> None:
        with self.lock:
            self.safety.on_encoder(self.clock(), position, event_time_s)
            readings, outputs = replace(self.safety.readings), replace(self.safety.outputs)
            self._after_input()
        self.on_sensors(readings, outputs)

    def on_analog(self, main_ratio: float, storage_ratio: float, battery_sensor_v: float) -> None:
        with self.lock:
            self.safety.on_analog(self.clock(), main_ratio, storage_ratio, battery_sensor_v)
            self._after_input()

    def on_device(self, device: str, attached: bool, cause: str = '') -> None:
        with self.lock:
            self.safety.on_device(self.clock(), device, attached, cause)
            self._after_input()

    # ---- commands ---------------------------------------------------------------------------
    def command(self, main_v: float, storage_v: float, arm: bool, sequence: int) -> Optional[str]:
        with self.lock:
            refused = self.safety.on_command(self.clock(), main_v, storage_v, arm, sequence)
            self._flush_log()
            return refused

    def estop(self, origin: str) -> Tuple[bool, str, int]:
        with self.lock:
            message = self.safety.estop(self.clock(), origin)
            self._after_input()
            return True, message, self.safety.faults

    def rearm(self, origin: str) -> Tuple[bool, str, int]:
        with self.lock:
            ok, message = self.safety.rearm(self.clock(), origin)
            self._flush_log()
            return ok, message, self.safety.faults

    # ---- lifecycle and frames ------------------------------------------------------------------
    def activate(self) -> None:
        with self.lock:
            self.backend.activate()
            self.safety.activate(self.clock())

    def deactivate(self) -> None:
        with self.lock:
            self.safety.deactivate()
            self.backend.deactivate()

    def frame(self) -> Outputs:
        """One servo frame: check the timeouts, compute the pulses, write them."""
        with self.lock:
            out = self.safety.frame(self.clock())
            self.backend.write(out.main_pulse_us, out.storage_pulse_us)
            self.frames += 1
            self._report_new()
            return out

    def check(self) -> bool:
        """Between frames: run the timeouts; on a new fault go neutral now. True if one was found."""
        with self.lock:
            self.safety.check_timeouts(self.clock())
            return self._after_input()

    # ---- internals --------------------------------------------------------------------------------
    def _after_input(self) -> bool:
        new = self.safety.take_new_faults()
        if new:
            out = self.safety.frame(self.clock())   # neutral now, recorded as the last output
            self.backend.write(out.main_pulse_us, out.storage_pulse_us)
            for bit, cause in new:
                self.on_fault(bit, cause)
        self._flush_log()
        return bool(new)

    def _report_new(self) -> None:
        for bit, cause in self.safety.take_new_faults():
            self.on_fault(bit, cause)
        self._flush_log()

    def _flush_log(self) -> None:
        for line in self.safety.take_log():
            self.on_log(line)
