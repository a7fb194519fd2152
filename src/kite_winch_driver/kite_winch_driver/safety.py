"""The driver's last line of safety: a pure state machine fed time, commands and sensor readings.

It returns the two servo pulses (neutral 1500 us on any fault) and the fault bits of
kite_interfaces/WinchSensors with a cause for each. Plain Python: the node calls it, the tests
drive it with their own clock. Times are seconds on one monotonic clock.

`Safety` joins its parts: the command gate (arming, watchdog: command_gate), the drive trips (trips),
the sensor trips (sensor_trips), the pulse frame (pulse_frame), sharing the readings and the fault latches
(safety_state); the limits are SafetySettings (safety_settings).

Latches and how they clear:
- COMMAND_STALE and NOT_ARMED: a fresh WinchCommand with arm=true (the controller re-arms).
- everything else (ESTOP and the hardware trips): rearm() (EStop service, rearm=true), only when
  the cause is gone; the driver is then NOT_ARMED until the controller re-arms.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import List, Optional, Tuple

from kite_model.contract import FAULT_COMMAND_STALE as COMMAND_STALE
from kite_model.contract import FAULT_DEVICE_DETACHED as DEVICE_DETACHED
from kite_model.contract import FAULT_ENCODER_STALE as ENCODER_STALE
from kite_model.contract import FAULT_ESTOP as ESTOP
from kite_model.contract import FAULT_MAIN_OVERCURRENT as MAIN_OVERCURRENT
from kite_model.contract import FAULT_NAMES
from kite_model.contract import FAULT_NOT_ARMED as NOT_ARMED
from kite_model.contract import FAULT_SENSOR_RANGE as SENSOR_RANGE
from kite_model.contract import FAULT_STORAGE_OVERSPEED as STORAGE_OVERSPEED
from kite_model.contract import FAULT_UNDERVOLTAGE as UNDERVOLTAGE
from kite_winch_driver import calibration as cal
from kite_winch_driver.command_gate import CommandGate
from kite_winch_driver.conversions import OverdriveWindow
from kite_winch_driver.current_clamp import CurrentClamp
from kite_winch_driver.pulse_frame import PulseFrame
from kite_winch_driver.safety_settings import SafetySettings
from kite_winch_driver.safety_state import Latches, Outputs, Readings, fault_names
from kite_winch_driver.sensor_trips import DeviceWatch, SensorRange, StuckCurrentSensors
from kite_winch_driver.trips import BatteryTrip, EncoderStaleTrip, MainCurrentTrip, StorageTrip

__all__ = ['Safety', 'SafetySettings', 'Readings', 'Outputs', 'fault_names', 'FAULT_NAMES', 'COMMAND_STALE',
           'DEVICE_DETACHED', 'ENCODER_STALE', 'ESTOP', 'MAIN_OVERCURRENT', 'NOT_ARMED', 'SENSOR_RANGE',
           'STORAGE_OVERSPEED', 'UNDERVOLTAGE']


@dataclass
class Safety:
    settings: SafetySettings = field(default_factory=SafetySettings)

    def __post_init__(self):
        s = self.settings
        self.readings = Readings()
        self.active = False
        self.latches = Latches()
        self.gate = CommandGate(self.latches)
        self.window = OverdriveWindow(s.storage_overdrive_max_s, s.storage_overdrive_cooldown_s)
        self.clamp = CurrentClamp()
        self.pulses = PulseFrame(self.latches, self.window, self.clamp)
        self.main = MainCurrentTrip(self.latches, self.readings)
        self.storage = StorageTrip(self.latches, self.readings)
        self.battery = BatteryTrip(self.latches, self.readings)
        self.encoder = EncoderStaleTrip(self.latches, self.readings)
        self.sensors = SensorRange(self.latches)
        self.stuck = StuckCurrentSensors(self.latches, s)
        self.devices = DeviceWatch(self.latches)

    def update_settings(self, settings: SafetySettings) -> None:
        """New limits (a parameter change); the overdrive window takes its new bounds."""
        self.settings = settings
        self.window.max_s = settings.storage_overdrive_max_s
        self.window.cooldown_s = settings.storage_overdrive_cooldown_s
        self.stuck.update_settings(settings)

    # ---- state ---------------------------------------------------------------------------
    @property
    def armed(self) -> bool:
        return self.gate.armed

    @property
    def sequence_gaps(self) -> int:
        return self.gate.sequence_gaps

    @property
    def outputs(self) -> Outputs:
        return self.pulses.out

    @property
    def faults(self) -> int:
        r = self.readings   # no drive before the first analog reading and the first encoder position
        waiting = DEVICE_DETACHED if self.active and (r.analog_time is None or r.encoder_time is None) else 0
        return self.latches.bits | waiting | (0 if self.gate.armed else NOT_ARMED)

    @property
    def cause(self) -> str:
        """The causes of the latched faults, oldest first; or why the outputs are held."""
        if self.latches.bits:
            return self.latches.text()
        if not self.active:
            return 'inactive: outputs neutral'
        if self.readings.analog_time is None:
            return 'waiting for the first sensor readings: outputs neutral'
        if self.readings.encoder_time is None:
            return ('no encoder reading since activation: the cable length is unknown, outputs neutral '
                    '(is the 1047 attached, or the sim publishing /hw/encoder?)')
        if not self.gate.armed:
            return self.latches.causes.get(NOT_ARMED, 'not armed: waiting for a WinchCommand with arm=true')
        return ''

    def take_new_faults(self) -> List[Tuple[int, str]]:
        """Faults latched since the last call, (bit, cause): publish them at once."""
        return self.latches.take_new()

    def take_log(self) -> List[str]:
        return self.latches.take_log()

    # ---- lifecycle ---------------------------------------------------------------------
    def activate(self, t: float) -> None:
        """Outputs engaged at neutral; not armed until the controller arms."""
        self.active = True
        self.gate.reset()
        self.encoder.since = t
        self.pulses.t = None
        self.window.reset()
        self.clamp.reset()
        self.pulses.out = Outputs(engaged=True, faults=self.faults, cause=self.cause)

    def deactivate(self) -> None:
        self.active = False
        self.gate.reset()

    # ---- inputs ------------------------------------------------------------------------
    def on_command(self, t: float, main_v: float, storage_v: float, arm: bool, sequence: int) -> Optional[str]:
        """A WinchCommand; returns why it was refused, or None."""
        return self.gate.on_command(t, main_v, storage_v, arm and self.active, sequence)

    def on_encoder(self, t: float, position: int, event_time_s: float) -> None:
        """An encoder event; t is when it was read (the device's time where known, else its arrival)."""
        r = self.readings
        if r.encoder_events and event_time_s > r.encoder_event_time_s:
            r.motor_speed_radps = ((int(position) - r.encoder_position) * 2.0 * math.pi
                                   / self.settings.winch.counts_per_rev / (event_time_s - r.encoder_event_time_s))
        r.encoder_position, r.encoder_event_time_s = int(position), event_time_s
        r.encoder_events += 1
        r.encoder_time = t if r.encoder_time is None else max(r.encoder_time, t)

    def on_analog(self, t: float, main_ratio: float, storage_ratio: float, battery_sensor_v: float) -> None:
        """One InterfaceKit reading; t is when it was read (the device's time where known, else its arrival).

        Every check here runs on reading times, so readings delivered late in a burst (a loaded machine)
        are judged as they were taken, not as the executor got round to them."""
        s, r, out = self.settings, self.readings, self.pulses.out
        r.main_ratio, r.storage_ratio, r.battery_sensor_v = main_ratio, storage_ratio, battery_sensor_v
        dt = 0.0 if r.analog_time is None else min(max(t - r.analog_time, 0.0), 0.1)
        r.analog_time = t if r.analog_time is None else max(r.analog_time, t)
        self.devices.on_device('analog', True)
        ok_main, ok_storage, ok_battery = self.sensors.check(s, main_ratio, storage_ratio, battery_sensor_v)
        if ok_main:
            r.main_current_a = cal.main_current_a(s, main_ratio)
            self.clamp.observe(t, r.main_current_a, out.main_applied_v, s.winch.resistance_ohm, s.servo_frame_s)
            self.main.check(s, t, dt)
            self.stuck.check(t, 'main', main_ratio, r.main_current_a,
                             {'voltage': out.main_applied_v, 'speed': r.motor_speed_at(t)})
            self.encoder.check(s, t, self.active)
        else:
            self.clamp.reset()   # no back emf from a reading that is not a current: no clamp on an old one
        if ok_storage:
            r.storage_current_a = cal.storage_current_a(s, storage_ratio)
            self.storage.check(s, t, dt, out.storage_applied_v, self.window.open)
            self.stuck.check(t, 'storage', storage_ratio, r.storage_current_a, {'voltage': out.storage_applied_v})
        if ok_battery:
            r.battery_v = cal.battery_voltage_v(s, battery_sensor_v)
            self.battery.check(s, t)

    def on_device(self, t: float, device: str, attached: bool, cause: str = '') -> None:
        """A device attached or went away (Phidget detach handler, or the sim seam fell silent)."""
        self.devices.on_device(device, attached, cause)

    def frames_stopped(self, t: float, gap_s: float) -> None:
        """The frame watchdog thread: no servo frame written for gap_s. Neutral, not armed until the controller
        re-arms (as the command watchdog: a stalled executor on a loaded machine resumes by itself)."""
        self.gate.armed = False
        self.latches.trip(COMMAND_STALE, f'servo frames stopped: none written for {gap_s:.3f} s (frame_watchdog_s '
                                         f'{self.settings.frame_watchdog_s:g}; executor stalled or a device call hung):'
                                         ' neutral written by the frame watchdog thread')

    def refuse_arming(self, why: str) -> None:
        """The controller asked to arm but something outside the safety forbids it (a failed polarity check)."""
        self.latches.causes[NOT_ARMED] = why

    def estop(self, t: float, origin: str) -> str:
        self.latches.trip(ESTOP, f'e-stop by {origin or "unknown"}')
        self.latches.note(f'e-stop by {origin or "unknown"} at t={t:.3f} s')
        return 'e-stop latched: outputs neutral'

    def rearm(self, t: float, origin: str) -> Tuple[bool, str]:
        """Clear the latched trips and the e-stop if no cause is present any more."""
        present = self.present_causes(t)
        if present:
            return False, 'rearm refused: ' + '; '.join(present)
        cleared = ', '.join(self.latches.clear_hardware()) or 'nothing'
        self.encoder.since = max(self.encoder.since, t)   # the stale-encoder clock restarts
        self.gate.armed = False
        self.latches.causes[NOT_ARMED] = f'rearmed by {origin or "unknown"}: waiting for a WinchCommand with arm=true'
        self.latches.note(f'rearmed by {origin or "unknown"}, cleared {cleared}')
        return True, f'rearmed (cleared {cleared}); outputs neutral until the controller arms'

    def present_causes(self, t: float) -> List[str]:
        """Conditions that still hold (they keep a trip from being cleared)."""
        s = self.settings
        return (self.devices.present() + self.sensors.present() + self.stuck.present() + self.main.present(s)
                + self.storage.present(s) + self.battery.present(s)
                + self.devices.present_timeout(s, t, self.readings.analog_time))

    # ---- outputs -----------------------------------------------------------------------
    def check_timeouts(self, t: float) -> None:
        """The watchdog and the analog sensor timeout (the stale encoder is judged at each reading)."""
        if not self.active:
            return
        self.gate.check_watchdog(t, self.settings.watchdog_timeout_s)
        self.devices.check_timeout(self.settings, t, self.readings.analog_time)

    def frame(self, t: float) -> Outputs:
        """The outputs for the servo frame at time t (call every servo_frame_s, and at once after a trip)."""
        s, battery = self.settings, self.readings.battery_v
        self.check_timeouts(t)
        hold = (not self.active or self.faults or self.gate.command is None
                or not (math.isfinite(battery) and battery > 0))
        out = self.pulses.frame(s, t, None if hold else self.gate.command, battery, self.active, self.faults,
                                self.cause)
        self.storage.record(s, t, out.storage_applied_v)
        return out
