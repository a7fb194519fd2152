"""The two servo pulses of a frame (plain Python): neutral at once while held, else the commanded voltages
within the main current clamp, each channel's limits, the storage drive's launch overdrive window and the
pulse slew limit.
"""
from __future__ import annotations

from typing import Optional

from kite_model.rc_pulse import voltage_from_pulse
from kite_winch_driver.command_gate import Command
from kite_winch_driver.conversions import OverdriveWindow, limited_pulse, slew
from kite_winch_driver.current_clamp import CurrentClamp
from kite_winch_driver.safety_settings import SafetySettings
from kite_winch_driver.safety_state import Latches, Outputs


class PulseFrame:
    def __init__(self, latches: Latches, window: OverdriveWindow, clamp: CurrentClamp):
        self.latches, self.window, self.clamp = latches, window, clamp
        self.out = Outputs()
        self.t: Optional[float] = None       # the last frame's time (the slew step)

    def frame(self, s: SafetySettings, t: float, command: Optional[Command], battery_v: float, engaged: bool,
              faults: int, cause: str) -> Outputs:
        """The outputs at time t: neutral when command is None (held), else the command's pulses."""
        dt = s.servo_frame_s if self.t is None else min(max(t - self.t, 0.0), 5 * s.servo_frame_s)
        self.t = t
        if command is None:
            if self.window.open:
                self.latches.note(self.window.update(t, False))
            self.out = Outputs(engaged=engaged, faults=faults, cause=cause)
            return self.out
        main_v, _ = self.clamp.clamp(command.main_v, s.main_clamp_current_a, s.winch.resistance_ohm)
        main, main_sat = limited_pulse(main_v, battery_v, s.main_limits)
        lo, hi = s.storage_limits.bounds()
        wanted, _ = limited_pulse(command.storage_v, battery_v, s.storage_limits, overdrive=True)
        note = self.window.update(t, not lo <= wanted <= hi) if s.storage_limits.has_overdrive else None
        if note:
            self.latches.note(note)
        storage, storage_sat = limited_pulse(command.storage_v, battery_v, s.storage_limits,
                                             overdrive=self.window.open)
        step = s.pulse_slew_us_per_s * dt
        main = slew(self.out.main_pulse_us, main, step)
        storage = slew(self.out.storage_pulse_us, storage, step)
        self.out = Outputs(main, storage, voltage_from_pulse(main, battery_v), voltage_from_pulse(storage, battery_v),
                           main_sat, storage_sat, True, faults, cause)
        return self.out
