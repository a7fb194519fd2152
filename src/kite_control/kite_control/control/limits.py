"""Hard limits applied to every demand, in every mode, after the mode's law.

Each rule clips the main drive voltage through the steady motor equation i = (V - K_e*omega)/R
(eq 3.25 with L di/dt ~ 0), so a current limit is a voltage window around the back emf:
- cable at the hard maximum and paying out: strongest braking the current limit allows;
- cable at the hard minimum and reeling in: no reel-in torque (V >= K_e*omega);
- while flying, never less pull than the tension margin: the current stays at or below
  -margin/(k*K_t) (eq 3.24 at steady speed), so slack is taken up and unloaded cable is not paid
  out (stopping the drum in slack instead leaves the tether slack);
- peak current: a set-point main_current_margin_a below main_current_peak_a (the driver trips at its own
  29 A after a few readings, so the controller must never be the one to cross it), the back emf taken
  at the motor speed predicted speed_lead_s ahead from the estimated acceleration (the estimate lags
  the drum: ~1 A of error per 0.1 s of lag); a limit never forces current: zero current at the present
  back emf always stays inside the window, whatever the prediction says;
- the continuous rating as an rms (I^2 t) filter of the measured current, held main_current_cont_margin_a under it
  (the driver's I^2 t trips at the rating);
- voltage: never beyond the drive limit nor the battery voltage.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import List, Optional, Tuple

from kite_control.control.settings import LimitSettings
from kite_model.back_emf import BackEmf
from kite_model.contract import (  # noqa: F401 (the flags, for the callers of this module)
    LIMIT_AIRSPEED_LOW,
    LIMIT_CABLE_BREAK,
    LIMIT_CABLE_MAX,
    LIMIT_CABLE_MIN,
    LIMIT_CURRENT_CONT,
    LIMIT_CURRENT_PEAK,
    LIMIT_DRIVER_FAULT,
    LIMIT_LINK_LOST,
    LIMIT_STALE_ESTIMATE,
    LIMIT_STALL,
    LIMIT_TENSION_HIGH,
    LIMIT_TENSION_LOW,
    LIMIT_VOLTAGE,
)
from kite_model.winch_settings import WinchSettings


@dataclass
class LimitInput:
    cable_length_m: float
    motor_speed_radps: float
    main_current_a: float
    tension_n: float
    battery_voltage_v: float
    flying: bool              # a cycling mode (DEPLOY, RETRIEVE, AUTO, ADAPTIVE): tension rule applies
    launch: bool              # storage overdrive allowed
    motor_accel_radps2: float = 0.0   # estimated motor acceleration: predicts the back emf ahead
    applied_voltage_v: Optional[float] = None   # main voltage applied now (with main_current_a: the back emf)
    reel_in: bool = False     # RETRIEVE, or a cycle's reel-in phase: the drum must not pay out
    tension_max_n: float = 0.0   # the mode's own tension bound (ADAPTIVE's), used instead of limits.tension_max_n


def _with_zero_current(lo: float, hi: float, emf_v: float) -> Tuple[float, float]:
    """The window widened to hold V = back emf: a current limit never forces current (an unconverged estimate's
    predicted speed would otherwise drive it into a slack drum)."""
    return min(lo, emf_v), max(hi, emf_v)


class Limits:
    def __init__(self, limits: LimitSettings, winch: WinchSettings):
        self.set_settings(limits, winch)
        self.reset()

    def set_settings(self, limits: LimitSettings, winch: WinchSettings) -> None:
        self.s, self.w = limits, winch

    def reset(self) -> None:
        self.mean_square_a2 = 0.0                       # rms filter state of the main current (I^2 t)
        self._raw_emf_v: Optional[float] = None        # back emf of the last raw current reading (guard)
        self._raw_i_a = 0.0                             # and that reading's current
        self._raw_emf_ahead_v: Optional[float] = None  # and predicted guard_lead_s ahead from its rate
        self._over_t: Optional[float] = None           # time of the last reading past (or heading past) the set-point
        self._back_emf = BackEmf()                      # of each raw reading, and its rate

    # ----- the fast inner current loop ---------------------------------------------------------
    # The window of apply() rests on the estimate, which lags the drum (lag estimator ~110 ms): when the slack
    # of a reel-in is taken up the drum's speed steps within one control period and the current leaps past
    # 29 A before the estimate moves. Each raw reading of the driver (125 Hz) gives the back emf directly,
    # V - R*i (eq 3.25, quasi-static: L/R ~ 2 ms), so past the set-point the command is re-clamped at once
    # around it, and held so for guard_hold_s while the estimate catches up.
    def observe_raw(self, t_s: float, main_current_a: float, applied_voltage_v: float) -> None:
        s, r_ohm = self.s, self.w.resistance_ohm
        emf, rate = self._back_emf.observe(t_s, main_current_a, applied_voltage_v, r_ohm)   # eq 3.25
        self._raw_emf_v, self._raw_emf_ahead_v = emf, emf + rate * s.guard_lead_s
        self._raw_i_a = main_current_a
        # past the set-point now, or heading there within the lead at the voltage applied now
        i_lim = self.current_limit_a()[0]
        i_ahead = (applied_voltage_v - self._raw_emf_ahead_v) / r_ohm
        if abs(main_current_a) > i_lim or abs(i_ahead) > i_lim:
            self._over_t = t_s

    def guard(self, t_s: float, main_v: float) -> Tuple[float, int]:
        """main_v clamped to the window around the raw back emf while the guard holds; (main_v, LIMIT_* flag)."""
        if self._over_t is None or self._raw_emf_v is None or t_s - self._over_t > self.s.guard_hold_s:
            return main_v, 0
        i_lim, flag = self.current_limit_a()
        r_i = self.w.resistance_ohm * i_lim
        # at the emf now and the emf predicted guard_lead_s ahead (a servo frame plus the latency): the
        # prediction may only tighten the window, as in apply()
        emfs = (self._raw_emf_v, self._raw_emf_ahead_v)
        lo, hi = max(emfs) - r_i, min(emfs) + r_i
        if lo > hi:
            lo, hi = self._raw_emf_v - r_i, self._raw_emf_v + r_i
        lo, hi = _with_zero_current(lo, hi, self._raw_emf_v)
        if lo <= main_v <= hi:
            return main_v, 0
        return min(max(main_v, lo), hi), flag

    @property
    def rms_current_a(self) -> float:
        return self.mean_square_a2 ** 0.5

    def current_limit_a(self) -> Tuple[float, int]:
        s = self.s
        peak = max(0.0, s.main_current_peak_a - s.main_current_margin_a)   # the set-point under the trip
        # the continuous set-point under the rating, where the driver's own I^2 t trips: at the rating itself
        # the two filters would tie and the driver trip
        cont = max(0.0, s.main_current_cont_a - s.main_current_cont_margin_a)
        if self.rms_current_a >= cont and cont < peak:
            return cont, LIMIT_CURRENT_CONT
        return peak, LIMIT_CURRENT_PEAK

    def observe(self, main_current_a: float, dt_s: float) -> None:
        """First-order rms filter: the motor's thermal state (continuous rating as I^2 t)."""
        a = min(1.0, dt_s / self.s.thermal_time_constant_s)
        self.mean_square_a2 += (main_current_a * main_current_a - self.mean_square_a2) * a

    def apply(self, main_v: float, storage_v: float, x: LimitInput) -> Tuple[float, float, int]:
        s, k_e = self.s, self.w.k_e_vs_per_rad
        emf = k_e * x.motor_speed_radps        # eq 3.25: back emf
        # and at the speed the drum will have when this command acts (the estimate lags)
        emf_ahead = k_e * (x.motor_speed_radps + x.motor_accel_radps2 * s.speed_lead_s)
        i_lim, i_flag = self.current_limit_a()
        flags = 0
        if x.flying:
            i_lim, i_flag = self._tension_cap(i_lim, i_flag, x.tension_max_n or self.s.tension_max_n)
        if x.flying:          # first: the cable-length rules below override it
            main_v, flags = self._tension_rules(main_v, x, emf, emf_ahead, i_lim)
        main_v, cable_flags = self._cable_rules(main_v, x, emf, i_lim)
        lo, hi = self._current_window(x, emf, emf_ahead, i_lim)
        if main_v < lo or main_v > hi:
            flags |= i_flag
            main_v = min(max(main_v, lo), hi)
        main_v, storage_v, v_flags = self._voltage_rules(main_v, storage_v, x)
        return main_v, storage_v, flags | cable_flags | v_flags

    def _tension_cap(self, i_lim: float, flag: int, t_max: float) -> Tuple[float, int]:
        """The current whose steady tension is t_max (eq 3.24): Table 7.5's highest tension."""
        w = self.w
        t_cap = t_max - self.s.tension_cap_margin_n
        cap = t_cap / w.tension_per_amp_n_per_a if t_max > 0.0 and t_cap > 0.0 else i_lim
        return (cap, LIMIT_TENSION_HIGH) if cap < i_lim else (i_lim, flag)

    def _tension_rules(self, main_v: float, x: LimitInput, emf: float, emf_ahead: float,
                       i_lim: float) -> Tuple[float, int]:
        s, w = self.s, self.w
        flags = LIMIT_TENSION_LOW if x.tension_n < s.tension_margin_n else 0
        # never less pull than the margin's worth of current (eq 3.24 at steady speed): slack is taken up, and
        # unloaded cable is not paid out
        i_floor = s.tension_margin_n / w.tension_per_amp_n_per_a
        # at the higher of the estimate's and the raw reading's back emf: where the lagging estimate still sees the
        # drum reeling in fast (a reel-in -> reel-out turn) its emf would make this "small pull" a full-current one
        emf_floor = emf if self._raw_emf_v is None else max(emf, self._raw_emf_v)
        main_v = min(main_v, emf_floor - w.resistance_ohm * i_floor)
        # a drum still paying out in a reel-in, or into slack (at the reel-out -> reel-in turn the glider stops
        # pulling within 0.15 s, the drum coasts on): brake it, at the raw back emf or the predicted one,
        # whichever is lower (the estimate lags and would brake on past zero into a reel-in run-away)
        emf_now = min(emf, emf_ahead) if self._raw_emf_v is None else min(self._raw_emf_v, emf_ahead)
        if (x.reel_in or x.tension_n < s.tension_margin_n) and emf_now > 0.0 and s.slack_brake_current_a > 0.0:
            main_v = min(main_v, emf_now - w.resistance_ohm * min(s.slack_brake_current_a, i_lim))
        return main_v, flags

    def _cable_rules(self, main_v: float, x: LimitInput, emf: float, i_lim: float) -> Tuple[float, int]:
        s, flags = self.s, 0
        if x.cable_length_m >= s.cable_hard_max_m:
            flags |= LIMIT_CABLE_MAX
            if x.motor_speed_radps > 0.0:
                main_v = min(main_v, emf - self.w.resistance_ohm * i_lim)
        if x.cable_length_m <= s.cable_hard_min_m:
            flags |= LIMIT_CABLE_MIN
            if x.motor_speed_radps <= 0.0:
                main_v = max(main_v, emf)
        return main_v, flags

    def _current_window(self, x: LimitInput, emf: float, emf_ahead: float, i_lim: float) -> Tuple[float, float]:
        """The voltages that keep the current within i_lim, at the present and the predicted speed (their
        intersection: a window widened along an acceleration the motor itself drives would feed it) and, once the
        measured current is past the set-point, at the back emf the measurement says (V - R*i, eq 3.25), which
        does not wait for the encoder's speed estimate."""
        r_ohm = self.w.resistance_ohm
        r_i = r_ohm * i_lim
        emfs: List[float] = [emf, emf_ahead]
        emf_meas = None
        if self._raw_emf_v is not None:
            # the raw reading's own pair (current, voltage applied with it): the estimate's current is lag-filtered
            if abs(self._raw_i_a) > i_lim:
                emf_meas = self._raw_emf_v
        elif x.applied_voltage_v is not None and abs(x.main_current_a) > i_lim:
            emf_meas = x.applied_voltage_v - r_ohm * x.main_current_a
        if emf_meas is not None:
            emfs.append(emf_meas)
        lo, hi = max(emfs) - r_i, min(emfs) + r_i
        if lo > hi:                       # they disagree by more than the window: trust the measurement
            lo, hi = (emf_meas - r_i, emf_meas + r_i) if emf_meas is not None else (0.5 * (emf + emf_ahead),) * 2
        # the present back emf: measured (a raw reading's, else V - R*i of the input's pair), else the estimate's
        present = emf_meas if emf_meas is not None else self._raw_emf_v if self._raw_emf_v is not None else emf
        return _with_zero_current(lo, hi, present)

    def _voltage_rules(self, main_v: float, storage_v: float, x: LimitInput) -> Tuple[float, float, int]:
        s, flags = self.s, 0
        v_max = s.main_voltage_max_v
        if x.battery_voltage_v > 0.0:
            v_max = min(v_max, x.battery_voltage_v)
        if abs(main_v) > v_max:
            flags |= LIMIT_VOLTAGE
            main_v = max(-v_max, min(v_max, main_v))
        vs_max = s.storage_overdrive_v if x.launch else s.storage_voltage_max_v
        if x.battery_voltage_v > 0.0:
            vs_max = min(vs_max, x.battery_voltage_v)
        if abs(storage_v) > vs_max:
            flags |= LIMIT_VOLTAGE
            storage_v = max(-vs_max, min(vs_max, storage_v))
        return main_v, storage_v, flags
