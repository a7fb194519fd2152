"""The thesis's estimator (10.3.6, Figure 10.14): lag filters, a lag differentiator, the winch equation.

Cable position from the encoder -> lag filter -> lag differentiator (speed) -> low-pass (speed);
speed -> lag differentiator (acceleration); currents and battery voltage -> lag filters; tension from
the winch equation with the filtered values (eq 3.26). Each stage adds about its time constant of
delay: the price the thesis paid for smoothing its noisy 10 Hz data.
"""
from __future__ import annotations

from kite_common.params import ParamSpec
from kite_control.estimation.base import SensorSample, StateEstimate
from kite_control.estimation.energy import POWER_BOUND_SPEC, BoundedEnergy, elec_power_generated_w, mech_power_w
from kite_control.estimation.lag_filter import LagDifferentiator, LagFilter
from kite_control.estimation.winch_model import ShaftModel, cable_length_m
from kite_model.winch import THESIS_WINCH, WinchParams

# The thesis gives the structure, not the values; these smooth the sim's sensor noise at 125 Hz.
LAG_SPECS = [
    ParamSpec('position_tau_s', 0.02, 'lag filter on the encoder cable position, s', 0.001, 10.0),
    ParamSpec('derivative_tau_s', 0.05, 'lag differentiator of the filtered position (speed), s', 0.001, 10.0),
    ParamSpec('speed_tau_s', 0.05, 'low-pass on the differentiated speed, s', 0.001, 10.0),
    ParamSpec('accel_tau_s', 0.1, 'lag differentiator of the speed (acceleration), s', 0.001, 10.0),
    ParamSpec('current_tau_s', 0.05, 'lag filter on the two motor currents, s', 0.001, 10.0),
    ParamSpec('battery_tau_s', 0.5, 'lag filter on the battery voltage, s', 0.001, 100.0),
    ParamSpec('storage_coupled', True, 'the storage drum pulls on the cable behind the capstan (as the sim)'),
    ParamSpec('valid_after_s', 0.3, 'estimate flagged valid this long after the first sample, s', 0.0, 100.0),
    POWER_BOUND_SPEC,
]


class LagEstimator:
    name = 'lag'

    def __init__(self, winch: WinchParams = THESIS_WINCH, position_tau_s: float = 0.02,
                 derivative_tau_s: float = 0.05, speed_tau_s: float = 0.05, accel_tau_s: float = 0.1,
                 current_tau_s: float = 0.05, battery_tau_s: float = 0.5, storage_coupled: bool = True,
                 valid_after_s: float = 0.3, mech_power_bound_w: float = POWER_BOUND_SPEC.default):
        self.winch = winch
        self.model = ShaftModel.from_winch(winch, storage_coupled)
        self._position = LagFilter(position_tau_s)
        self._speed_d = LagDifferentiator(derivative_tau_s)
        self._speed = LagFilter(speed_tau_s)
        self._accel_d = LagDifferentiator(accel_tau_s)
        self._main_i = LagFilter(current_tau_s)
        self._storage_i = LagFilter(current_tau_s)
        self._battery = LagFilter(battery_tau_s)
        self._valid_after_s = valid_after_s
        self._energy = BoundedEnergy(mech_power_bound_w)
        self.reset()

    def reset(self) -> None:
        for f in (self._position, self._speed_d, self._speed, self._accel_d, self._main_i, self._storage_i,
                  self._battery):
            f.reset()
        self._energy.reset()
        self._t_prev = None
        self._t_first = None

    @property
    def stats(self) -> dict:
        return {'power_faults': self._energy.power_faults}

    def update(self, s: SensorSample) -> StateEstimate:
        dt = 0.0 if self._t_prev is None else s.t_s - self._t_prev
        if self._t_first is None:
            self._t_first = s.t_s
        if dt >= 0.0:
            self._t_prev = s.t_s
        else:
            dt = 0.0  # an older sample: use its values, do not run the filters backwards
        length = cable_length_m(s.encoder_count, self.winch)
        pos = self._position.update(length, dt)
        v_raw = self._speed_d.update(pos, dt)
        v = self._speed.update(v_raw, dt)
        a = self._accel_d.update(v, dt)
        i_main = self._main_i.update(s.main_current_a, dt)
        i_storage = self._storage_i.update(s.storage_current_a, dt)
        v_batt = self._battery.update(s.battery_voltage_v, dt)
        k = self.winch.k
        tension = max(0.0, self.model.tension(k * v, k * a, i_main, i_storage))  # eq 3.26
        p_mech = mech_power_w(tension, v)
        p_elec = elec_power_generated_w(s.main_applied_voltage_v, i_main)
        settled = (s.t_s - self._t_first) >= self._valid_after_s
        valid, e_mech, e_elec = self._energy.update(s.t_s, p_mech, p_elec, settled)
        return StateEstimate(
            t_s=s.t_s, estimator=self.name, cable_length_m=pos, cable_speed_mps=v, cable_accel_mps2=a,
            motor_speed_radps=k * v, tension_n=tension, main_current_a=i_main, storage_current_a=i_storage,
            battery_voltage_v=v_batt, main_applied_voltage_v=s.main_applied_voltage_v,
            storage_applied_voltage_v=s.storage_applied_voltage_v, mech_power_w=p_mech,
            elec_power_generated_w=p_elec, mech_energy_j=e_mech, elec_energy_generated_j=e_elec,
            valid=valid)
