"""The driver core: a backend joined to the safety state machine on one clock (plain Python).

The node (or a test) feeds commands and calls frame() every servo frame; sensor readings arrive from
the backend as a SensorSink, possibly on the backend's threads (the Phidget library's).

Locking: `lock` guards the safety state only and is never held while calling the backend or a
callback, so a library thread delivering an event cannot deadlock against a write in progress.
Writes take `write_lock` and always send the newest outputs, so a frame computed before a trip can
never land after the trip's neutral. Readings may carry the time they were taken (the sim's header stamps,
on our monotonic clock): the safety checks judge them by it, not by when the executor got round to them.
A new fault asks for a neutral write at once through `urgent`
(default: write now, on the calling thread; the node routes writes from foreign threads to its
executor) and is reported through on_fault; each encoder event is reported through on_sensors.
"""
from __future__ import annotations

import threading
import time
from dataclasses import replace
from typing import Callable, List, Optional, Tuple

from kite_winch_driver.backends.base import Backend
from kite_winch_driver.safety import Outputs, Readings, Safety, SafetySettings

# A device stamp older than this is not believed (a wrong clock): the reading counts as taken on arrival.
MAX_READING_AGE_S = 2.0


class DriverCore:
    def __init__(self, backend: Backend, settings: SafetySettings = SafetySettings(),
                 clock: Callable[[], float] = time.monotonic,
                 on_fault: Callable[[int, str], None] = lambda bit, cause: None,
                 on_sensors: Callable[[Readings, Outputs], None] = lambda readings, outputs: None,
                 on_log: Callable[[str], None] = lambda line: None,
                 urgent: Optional[Callable[[], None]] = None):
        self.backend = backend
        self.safety = Safety(settings)
        self.clock = clock
        self.on_fault, self.on_sensors, self.on_log = on_fault, on_sensors, on_log
        self.urgent = urgent or self.write_latest
        self.lock = threading.RLock()
        self.write_lock = threading.RLock()
        self.frames = 0
        self.estop_written_at = float('nan')   # clock() when the last e-stop's neutral was written

    # ---- SensorSink (backend threads) ------------------------------------------------------
    def reading_time(self, reading_time_s: Optional[float]) -> float:
        """When a reading was taken on our clock: the backend's figure (the device's stamp) if it has one and
        it is plausible (not in the future, at most MAX_READING_AGE_S old), else now (its arrival)."""
        now = self.clock()
        if reading_time_s is None or not now - MAX_READING_AGE_S <= reading_time_s:
            return now
        return min(reading_time_s, now)

    def on_encoder(self, position: int, position_change: int, time_change_ms: float, event_time_s: float,
                   reading_time_s: Optional[float] = None) -> None:
        with self.lock:
            self.safety.on_encoder(self.reading_time(reading_time_s), position, event_time_s)
            readings, outputs = replace(self.safety.readings), replace(self.safety.outputs)
            news = self._neutral_if_new_faults()
        self._report(news, urgent=True)
        self.on_sensors(readings, outputs)

    def on_analog(self, main_ratio: float, storage_ratio: float, battery_sensor_v: float,
                  reading_time_s: Optional[float] = None) -> None:
        with self.lock:
            self.safety.on_analog(self.reading_time(reading_time_s), main_ratio, storage_ratio, battery_sensor_v)
            news = self._neutral_if_new_faults()
        self._report(news, urgent=True)

    def on_device(self, device: str, attached: bool, cause: str = '') -> None:
        with self.lock:
            self.safety.on_device(self.clock(), device, attached, cause)
            news = self._neutral_if_new_faults()
        self._report(news, urgent=True)

    # ---- commands ---------------------------------------------------------------------------
    def command(self, main_v: float, storage_v: float, arm: bool, sequence: int) -> Optional[str]:
        with self.lock:
            refused = self.safety.on_command(self.clock(), main_v, storage_v, arm, sequence)
            logs = self.safety.take_log()
        self._emit_log(logs)
        return refused

    def estop(self, origin: str) -> Tuple[bool, str, int]:
        with self.lock:
            message = self.safety.estop(self.clock(), origin)
            news = self._neutral_if_new_faults()
            faults = self.safety.faults
        self.write_latest()                 # neutral now, on this thread, before answering
        self.estop_written_at = self.clock()
        self._report(news, urgent=False)
        return True, message, faults

    def rearm(self, origin: str) -> Tuple[bool, str, int]:
        with self.lock:
            ok, message = self.safety.rearm(self.clock(), origin)
            faults, logs = self.safety.faults, self.safety.take_log()
        self._emit_log(logs)
        return ok, message, faults

    # ---- lifecycle and frames ------------------------------------------------------------------
    def activate(self) -> None:
        with self.write_lock:
            self.backend.activate()
        with self.lock:
            self.safety.activate(self.clock())

    def deactivate(self) -> None:
        with self.lock:
            self.safety.deactivate()
        with self.write_lock:
            self.backend.deactivate()

    def frame(self) -> Outputs:
        """One servo frame: check the timeouts, compute the pulses, write them."""
        with self.lock:
            out = self.safety.frame(self.clock())
            self.frames += 1
            news = self._take_news()
        self.write_latest()
        self._report(news, urgent=False)
        return out

    def check(self) -> bool:
        """Between frames: run the timeouts; on a new fault go neutral now. True if one was found."""
        with self.lock:
            self.safety.check_timeouts(self.clock())
            news = self._neutral_if_new_faults()
        self._report(news, urgent=True)
        return bool(news[0])

    def write_latest(self) -> None:
        """Write the newest outputs (whatever thread computed them)."""
        with self.write_lock:
            with self.lock:
                out = self.safety.outputs
            self.backend.write(out.main_pulse_us, out.storage_pulse_us)

    # ---- internals (called with `lock` held) ------------------------------------------------------
    def _take_news(self) -> Tuple[List[Tuple[int, str]], List[str]]:
        return self.safety.take_new_faults(), self.safety.take_log()

    def _neutral_if_new_faults(self) -> Tuple[List[Tuple[int, str]], List[str]]:
        news = self._take_news()
        if news[0]:
            self.safety.frame(self.clock())   # neutral outputs recorded now; written by _report
            news = (news[0], news[1] + self.safety.take_log())
        return news

    # ---- internals (called without `lock`) ----------------------------------------------------------
    def _report(self, news: Tuple[List[Tuple[int, str]], List[str]], urgent: bool) -> None:
        faults, logs = news
        if faults and urgent:
            self.urgent()
        for bit, cause in faults:
            self.on_fault(bit, cause)
        self._emit_log(logs)

    def _emit_log(self, logs: List[str]) -> None:
        for line in logs:
            self.on_log(line)
