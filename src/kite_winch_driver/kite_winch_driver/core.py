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
executor) and is reported through on_fault; each encoder event, and each analog reading with no report in most of
the analog interval before it (the encoder silent), is reported through on_sensors.

The field day's parts: the encoder's raw position goes through the cable-length reference (its polarity and
offset, cable_reference) before the safety sees it; the pulses are mirrored on the wire for a reversed drive
(calibration.wire_pulses); the driver's own jogs run through the safety (jog_runner); and a frame watchdog
thread (frame_watchdog) writes neutral when frames stop, without the write lock a hung writer holds.
"""
from __future__ import annotations

import math
import threading
import time
from dataclasses import replace
from typing import Callable, List, Optional, Tuple

from kite_winch_driver.backends.base import Backend
from kite_winch_driver.cable_reference import CableReference
from kite_winch_driver.calibration import wire_pulses
from kite_winch_driver.frame_watchdog import FrameWatchdog
from kite_winch_driver.jog import JogRequest
from kite_winch_driver.jog_runner import Done, JogRunner
from kite_winch_driver.safety import Outputs, Readings, Safety, SafetySettings

# A device stamp older than this is not believed (a wrong clock): the reading counts as taken on arrival.
MAX_READING_AGE_S = 2.0
# An analog reading is reported when no report came in this fraction of the interval since the last one (an
# encoder event and the analog reading of the same data interval make one report).
SILENT_FRACTION = 0.75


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
        self._reported_at = self._analog_at = -math.inf     # reading times of the last report, the last analog
        self.estop_written_at = float('nan')   # clock() when the last e-stop's neutral was written
        w = settings.winch
        self.reference = CableReference(w.gear_ratio, w.capstan_radius_m, w.counts_per_rev,
                                        settings.polarity.encoder_reversed)
        self.jogs = JogRunner(self.safety)
        self.watchdog = FrameWatchdog(settings.frame_watchdog_s, self._frames_stopped, clock)
        self.safe_generation = 0                # counts the frame watchdog's neutral writes
        self.stall_neutral_at = float('nan')    # clock() when the frame watchdog last wrote neutral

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
            t = self.reading_time(reading_time_s)
            position = self.reference.position(position)
            self.safety.on_encoder(t, position, event_time_s)
            self.jogs.note_encoder(t, position, self.reference.sign * int(position_change))
            readings, outputs = replace(self.safety.readings), replace(self.safety.outputs)
            news = self._neutral_if_new_faults()
            self._reported_at = t
        self._report(news, urgent=True)
        self.on_sensors(readings, outputs)

    def on_analog(self, main_ratio: float, storage_ratio: float, battery_sensor_v: float,
                  reading_time_s: Optional[float] = None) -> None:
        """Reported too when nothing was in most of the last analog interval: with the drum slow or still the
        encoder is silent, and a command must not wait for (or be computed from) a reading older than that."""
        with self.lock:
            t = self.reading_time(reading_time_s)
            self.safety.on_analog(t, main_ratio, storage_ratio, battery_sensor_v)
            self.jogs.note_analog(t)
            news = self._neutral_if_new_faults()
            interval = t - self._analog_at if self._analog_at > -math.inf else 0.0     # the first: reported
            silent = t - self._reported_at > SILENT_FRACTION * interval
            self._analog_at = t
            if silent:
                self._reported_at = t
            readings, outputs = replace(self.safety.readings), replace(self.safety.outputs)
        self._report(news, urgent=True)
        if silent:
            self.on_sensors(readings, outputs)

    def on_device(self, device: str, attached: bool, cause: str = '') -> None:
        with self.lock:
            self.safety.on_device(self.clock(), device, attached, cause)
            news = self._neutral_if_new_faults()
        self._report(news, urgent=True)

    # ---- commands ---------------------------------------------------------------------------
    def command(self, main_v: float, storage_v: float, arm: bool, sequence: int) -> Optional[str]:
        """A WinchCommand from the controller; returns why it was refused (or why arming was), or None."""
        with self.lock:
            if self.jogs.busy:
                return f'refused command {sequence}: a jog is running (the driver drives itself until it ends)'
            block = self.jogs.polarity.blocks_arming() if arm and not self.safety.armed else None
            if block:
                self.safety.refuse_arming(block)
            refused = self.safety.on_command(self.clock(), main_v, storage_v, arm and not block, sequence) or block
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
        self.watchdog.start()

    def deactivate(self) -> None:
        self.watchdog.stop()
        with self.lock:
            self.jogs.abort('jog aborted: the driver was deactivated')
            self.safety.deactivate()
        with self.write_lock:
            self.backend.deactivate()

    def update_settings(self, settings: SafetySettings) -> None:
        """New parameter values (the node checked them): the safety, the reference, the watchdog follow."""
        w = settings.winch
        with self.lock:
            self.safety.update_settings(settings)
            self.reference.set_reversed(settings.polarity.encoder_reversed)
            self.reference.set_geometry(w.gear_ratio, w.capstan_radius_m, w.counts_per_rev)
            self.jogs.polarity.settings_changed(settings.polarity)
            self.watchdog.timeout_s = settings.frame_watchdog_s

    def frame(self) -> Outputs:
        """One servo frame: run a jog, check the timeouts, compute the pulses, write them."""
        self.backend.poll()   # the timeouts judge the newest reading that has arrived
        with self.lock:
            t = self.clock()
            done = self.jogs.step(t)
            out = self.safety.frame(t)
            self.frames += 1
            news = self._take_news()
        self.write_latest()
        self._report(news, urgent=False)
        if done is not None:
            done[0](done[1])
        return out

    def start_jog(self, request: JogRequest, on_done: Done) -> Optional[str]:
        """Start a jog; on_done(result) is called from a frame when it ends. Returns why it was refused."""
        with self.lock:
            why = self.jogs.start(self.clock(), request, True, on_done)
            logs = self.safety.take_log()
        self._emit_log(logs)
        return why

    def end_jog(self, why: str) -> None:
        """Abort a running jog and answer it now (the driver is closing: no more frames)."""
        with self.lock:
            self.jogs.abort(why)
            done = self.jogs.step(self.clock())
        if done is not None:
            done[0](done[1])

    def set_cable_length(self, length_m: float, confirm: bool, max_length_m: float) -> Tuple[bool, str]:
        """set_cable_length: the present count is length_m paid out (or the restored length is confirmed)."""
        with self.lock:
            ref, r = self.reference, self.safety.readings
            if confirm:
                was = ref.unverified
                ref.confirm()
                return True, (f'cable length {ref.length_m():.2f} m confirmed' if was
                              else f'cable length {ref.length_m():.2f} m (it was not unverified)')
            if not (math.isfinite(length_m) and 0.0 <= length_m <= max_length_m):
                return False, (f'refused: length_m {length_m!r} must be a number in [0, cable.max_length_m '
                               f'{max_length_m:g}] m')
            speed = r.motor_speed_at(self.clock())
            still = self.safety.settings.jog.still_speed_radps
            if abs(speed) > still:
                return False, (f'refused: the main motor turns at {speed:.1f} rad/s; set the length with the winch '
                               f'still (below jog.still_speed_radps {still:g})')
            before = ref.length_m()
            count = ref.set_length(length_m)
            if ref.raw is not None:
                self.safety.readings.encoder_position = self.jogs.count = count
        return True, f'cable length set to {length_m:.2f} m at count {count} (was {before:.2f} m)'

    def check(self) -> bool:
        """Between frames: run the timeouts; on a new fault go neutral now. True if one was found."""
        self.backend.poll()
        with self.lock:
            self.safety.check_timeouts(self.clock())
            news = self._neutral_if_new_faults()
        self._report(news, urgent=True)
        return bool(news[0])

    def write_latest(self) -> None:
        """Write the newest outputs (whatever thread computed them), mirrored for a reversed drive."""
        with self.write_lock:
            with self.lock:
                out, s, generation = self.safety.outputs, self.safety.settings, self.safe_generation
            self.backend.write(*wire_pulses(s, out.main_pulse_us, out.storage_pulse_us))
            if self.safe_generation != generation:
                self.backend.go_safe()      # the frame watchdog wrote neutral while this write hung: it was stale
        self.watchdog.kick()

    def _frames_stopped(self, gap_s: float) -> None:
        """The frame watchdog thread: neutral now, without the write lock (the writer may be what hung)."""
        with self.lock:
            if not (self.safety.active and (self.safety.armed or self.jogs.busy)):
                return          # the outputs are held neutral already: a late frame changes nothing
            self.safety.frames_stopped(self.clock(), gap_s)
            self.jogs.abort(f'jog aborted: servo frames stopped for {gap_s:.3f} s')
            news = self._neutral_if_new_faults()
            self.safe_generation += 1
        self.backend.go_safe()
        self.stall_neutral_at = self.clock()
        self._report(news, urgent=False)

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
