"""A Kalman filter of the winch: the "optimal observer" the thesis left as future work (10.3.6, 8.9).

State x = [theta (motor angle, rad), omega (rad/s), T (tether tension, N)], pay-out positive.
Model (eq 3.23 with the lumped load of eq 3.26, DESIGN.md section 4):
    theta' = omega
    J omega' = K_t i + K_st i_s + T/k - b omega + w_torque   (measured currents as inputs; i_s: the
                                                 storage drum behind the capstan, winch_model.ShaftModel)
    T' = w_tension                                   (random walk: the glider's pull is not modelled)
Measurements:
  - the encoder angle at its device event time (irregular; late events are referred back through the
    model, repeated events are used once, missing ones just leave the prediction running);
  - optionally V_applied - R i = K_e omega (eq 3.24, quasi-static: L/R ~ 2 ms), a speed measurement that
    is independent of the encoder and anchors the speed when the encoder is still.
The discretisation is exact for the linear model over each (irregular) step; updates are in Joseph form
and only the upper triangle of the covariance is computed (then mirrored), so it stays symmetric positive
definite (kalman_model). Plain floats, no random numbers and no clock: the same samples give the same
estimates bit for bit.
"""
from __future__ import annotations

import math
from collections import deque
from typing import List, Optional

import numpy as np

from kite_common.params import ParamSpec
from kite_control.estimation.base import SensorSample, StateEstimate
from kite_control.estimation.convergence import CONVERGENCE_SPECS, Convergence
from kite_control.estimation.energy import POWER_BOUND_SPEC, BoundedEnergy, elec_power_generated_w, mech_power_w
from kite_control.estimation.kalman_constants import (
    COUNT_INTERVAL_S,
    COUNT_RAD,
    HOLD_S,
    INIT_TENSION_SIGMA_N,
    MAX_SPEED_JUMP_RADPS,
    REINIT_AFTER_REJECTS,
    SATURATED_SIGMA_A,
    STILL_S,
)
from kite_control.estimation.kalman_model import (
    DiscreteShaft,
    Mat,
    dot3,
    initial_state,
    innovation_variance,
    joseph_update,
)
from kite_control.estimation.kalman_timing import DeviceClock, DriveTorque
from kite_control.estimation.lag_filter import LagFilter
from kite_control.estimation.winch_model import ShaftModel, motor_angle_rad
from kite_model.winch import THESIS_WINCH, WinchParams

KALMAN_SPECS = [
    ParamSpec('encoder_noise_counts', 0.5, 'encoder noise beyond quantisation (1 sigma), counts', 0.0, 1000.0),
    ParamSpec('current_noise_a', 0.3, 'main current sensor noise (1 sigma per sample), A', 0.0, 50.0),
    ParamSpec('torque_noise_nm_sqrts', 0.02, 'unmodelled torque on the motor (white, density), N*m*sqrt(s)',
              0.0, 100.0),
    ParamSpec('tension_walk_n_per_sqrts', 1000.0, 'random walk of the tension (density), N/sqrt(s)', 0.01, 1e5),
    ParamSpec('voltage_noise_v', 1.0, 'mismatch of V - R*i - K_e*omega (1 sigma); 0 = do not use voltage, V',
              0.0, 100.0),
    ParamSpec('current_range_a', 37.0, 'a current at or beyond this is the sensor saturated (1122: +-37.9 A), A',
              1.0, 1000.0),
    ParamSpec('voltage_max_current_a', 24.0, 'use the voltage only below this main current (the Sabertooth '
              'trims the voltage when it limits the current), A', 0.0, 1000.0),
    ParamSpec('gate_sigma', 6.0, 'reject a measurement whose innovation exceeds this many sigma', 2.0, 1000.0),
    ParamSpec('max_late_s', 0.25, 'drop encoder events older than this relative to the sample time, s', 0.0, 10.0),
    ParamSpec('reset_gap_s', 1.0, 're-initialise after a gap between samples longer than this, s', 0.01, 3600.0),
    ParamSpec('current_tau_s', 0.02, 'lag filter on the reported currents (display, acceleration), s', 0.001, 10.0),
    ParamSpec('battery_tau_s', 0.5, 'lag filter on the reported battery voltage, s', 0.001, 100.0),
    ParamSpec('storage_coupled', True, 'the storage drum pulls on the cable behind the capstan (as the sim)'),
    ParamSpec('valid_speed_sigma_radps', 20.0, 'estimate valid once the speed uncertainty is below this, rad/s',
              0.01, 1e4),
    *CONVERGENCE_SPECS,
    POWER_BOUND_SPEC,
]

STAT_NAMES = ('encoder_updates', 'encoder_repeats', 'encoder_late', 'encoder_dropped_late', 'encoder_rejected',
              'voltage_updates', 'voltage_rejected', 'reinits', 'current_saturated', 'encoder_jumps',
              'encoder_still', 'power_faults')


class KalmanEstimator:
    name = 'kalman'

    def __init__(self, winch: WinchParams = THESIS_WINCH, encoder_noise_counts: float = 0.5,
                 current_noise_a: float = 0.3, current_range_a: float = 37.0,
                 voltage_max_current_a: float = 24.0, torque_noise_nm_sqrts: float = 0.02,
                 tension_walk_n_per_sqrts: float = 1000.0, voltage_noise_v: float = 1.0, gate_sigma: float = 6.0,
                 max_late_s: float = 0.25, reset_gap_s: float = 1.0, current_tau_s: float = 0.02,
                 battery_tau_s: float = 0.5, storage_coupled: bool = True, valid_speed_sigma_radps: float = 20.0,
                 valid_tension_sigma_n: float = 100.0, converge_samples: int = 8, converge_nis: float = 9.0,
                 mech_power_bound_w: float = POWER_BOUND_SPEC.default):
        self.winch = winch
        self.model = mod = ShaftModel.from_winch(winch, storage_coupled)
        self._shaft = DiscreteShaft(mod, torque_noise_nm_sqrts, tension_walk_n_per_sqrts)
        self._J, self._ke, self._b, self._r, self._k = mod.inertia, mod.k_e, mod.friction, mod.resistance, mod.k
        # encoder: uniform quantisation (q^2/12) plus extra noise
        self._r_enc = COUNT_RAD ** 2 / 12.0 + (encoder_noise_counts * COUNT_RAD) ** 2
        self._sigma_i = self._input_sigma_a = current_noise_a
        self._current_range_a = current_range_a
        self._voltage_max_current_a = voltage_max_current_a
        self._use_voltage = voltage_noise_v > 0.0
        self._r_volt = voltage_noise_v ** 2 + (self._r * current_noise_a) ** 2
        self._gate2 = gate_sigma ** 2
        self._max_late_s = max_late_s
        self._reset_gap_s = reset_gap_s
        self._valid_sigma2 = valid_speed_sigma_radps ** 2
        self._convergence = Convergence(valid_speed_sigma_radps, valid_tension_sigma_n, converge_samples, converge_nis)
        self._main_i = LagFilter(current_tau_s)
        self._storage_i = LagFilter(current_tau_s)
        self._battery = LagFilter(battery_tau_s)
        self._energy = BoundedEnergy(mech_power_bound_w)
        self.reset()

    # -- bookkeeping ---------------------------------------------------------------------------------
    def reset(self) -> None:
        self._x: Optional[List[float]] = None
        self._P: Optional[Mat] = None
        self._t: Optional[float] = None          # the filter's time, on the encoder's device clock, s
        self._t_sample: Optional[float] = None   # the last sample's time, s
        self._last_analog = None
        self._clock, self._torque = DeviceClock(), DriveTorque()
        self._recent_events: deque = deque(maxlen=16)
        self._rejects = 0
        self._dropped_in_row = 0
        self.stats = dict.fromkeys(STAT_NAMES, 0)
        for f in (self._main_i, self._storage_i, self._battery):
            f.reset()
        self._energy.reset()

    @property
    def x(self) -> np.ndarray:
        """State [theta rad, omega rad/s, T N] (a copy)."""
        return np.array(self._x)

    @property
    def P(self) -> np.ndarray:
        """Its covariance (a copy)."""
        return np.array(self._P)

    def covariance(self) -> np.ndarray:
        return self.P

    # -- the filter ----------------------------------------------------------------------------------
    def _advance(self, t_to: float) -> None:
        """Predict the filter forward to t_to; the torque over the step as the mean of its two ends."""
        dt = t_to - self._t
        if dt > 0.0:
            self._x, self._P = self._shaft.predict(self._x, self._P, dt, self._torque.mean(self._t, t_to),
                                                   self._input_sigma_a)
            self._t = t_to

    def _update(self, z: float, h: List[float], z_pred: float, r: float, gate: bool = True) -> bool:
        """Scalar update in Joseph form; False (and no change) if the innovation fails the gate."""
        if h[0] != 0.0:   # an encoder angle: how well it was predicted is the start-up test's evidence
            self._convergence.note((z - z_pred) ** 2 / innovation_variance(self._P, h, r)[1] if gate else math.inf)
        updated = joseph_update(self._x, self._P, z, h, z_pred, r, self._gate2 if gate else None)
        if updated is None:
            return False
        self._x, self._P = updated
        return True

    def _init_state(self, s: SensorSample) -> None:
        self._x, self._P = initial_state(self.model, s, self._r_enc, self._use_voltage)
        self._recent_events.clear()
        self._recent_events.append((s.encoder_event_time_s, s.encoder_count))
        self._t = self._t_enc = s.encoder_event_time_s
        self._clock.start(s.t_s, s.encoder_event_time_s)
        self._dropped_in_row = 0
        self._rejects = 0
        self._convergence.reset()   # a fresh start converges again before it is valid

    def _reinit(self, s: SensorSample) -> None:
        self.stats['reinits'] += 1
        self._init_state(s)

    def _start(self, s: SensorSample, torque_nm: float) -> None:
        """The first sample, or the first after a gap: the filter starts again from it."""
        if self._x is not None:
            self.stats['reinits'] += 1
        self._init_state(s)
        self._last_analog = None
        self._torque.clear()
        self._torque.note(self._t, torque_nm)

    # -- measurements --------------------------------------------------------------------------------
    def _encoder(self, s: SensorSample) -> bool:
        """Use the sample's encoder event; True if it was a new one."""
        event = (s.encoder_event_time_s, s.encoder_count)
        if event in self._recent_events:
            self.stats['encoder_repeats'] += 1   # the same event again: no new information
            return False
        self._recent_events.append(event)
        self._clock.note(s.t_s, s.encoder_event_time_s)
        t_event = s.encoder_event_time_s
        self._dropped_in_row = 0 if t_event >= self._t - self._max_late_s else self._dropped_in_row
        z = motor_angle_rad(s.encoder_count)
        if t_event >= self._t:
            self._advance(t_event)   # in order: the filter runs on the events' own times
            h, z_pred, r = [1.0, 0.0, 0.0], self._x[0], self._r_enc
        elif self._t - t_event > self._max_late_s:
            self._drop_late(s)
            return True
        else:
            h, z_pred, r = self._late_measurement(t_event)
        if self._update(z, h, z_pred, r):
            self.stats['encoder_updates'] += 1
            self._rejects = 0
            self._t_enc = max(self._t_enc, t_event)
        else:
            self._outside_gate(s, t_event, z, h, z_pred, r)
        return True

    def _drop_late(self, s: SensorSample) -> None:
        self.stats['encoder_dropped_late'] += 1
        self._dropped_in_row += 1
        if self._dropped_in_row >= REINIT_AFTER_REJECTS:
            self._reinit(s)   # the device clock went back (a reset): start again from it

    def _late_measurement(self, t_event: float):
        """An event older than the filter's time: (h, z_pred, r) referred back through the model."""
        late_s = self._t - t_event
        self.stats['encoder_late'] += 1
        phi, gamma = self._shaft.transition(-late_s)
        h = phi[0]
        z_pred = dot3(h, self._x) + gamma[0] * self._torque.mean(t_event, self._t) / self._J
        # the state now already saw the gap: its process noise adds to the measurement's variance
        q_gap = self._shaft.process_noise(late_s, self._shaft.transition(late_s)[1], self._input_sigma_a)
        return h, z_pred, self._r_enc + q_gap[0][0]

    def _outside_gate(self, s: SensorSample, t_event: float, z: float, h, z_pred: float, r: float) -> None:
        """Too far from the prediction: a plausible speed step is taken as real, anything bigger rejected."""
        since = max(t_event - self._t_enc, COUNT_INTERVAL_S)
        jump = abs(z - z_pred) / since
        if t_event >= self._t and jump <= MAX_SPEED_JUMP_RADPS:
            self._P[0][0] += (z - z_pred) ** 2   # the tether snapping taut: widen, then take it
            self._P[1][1] += (2.0 * jump) ** 2
            self._P[2][2] += INIT_TENSION_SIGMA_N ** 2
            self._update(z, h, z_pred, r, gate=False)
            self.stats['encoder_jumps'] += 1
            self._rejects = 0
            self._t_enc = t_event
            return
        self.stats['encoder_rejected'] += 1
        self._rejects += 1
        if self._rejects >= REINIT_AFTER_REJECTS:
            self._reinit(s)

    def _voltage(self, s: SensorSample) -> None:
        """V - R i = K_e omega at the sample time (eq 3.24), once per distinct analog reading."""
        key = (s.main_applied_voltage_v, s.main_current_a, s.storage_current_a)
        if key == self._last_analog:
            return
        self._last_analog = key
        t_dev = self._clock.device_time(s.t_s)
        gap = t_dev - self._t
        phi, gamma = self._shaft.transition(gap)
        ke = self._ke
        h = [ke * phi[1][0], ke * phi[1][1], ke * phi[1][2]]
        z_pred = dot3(h, self._x) + ke * gamma[1] * self._torque.mean(self._t, t_dev) / self._J
        q_gap = ke * ke * self._shaft.process_noise(abs(gap), gamma, self._input_sigma_a)[1][1] if gap else 0.0
        z = s.main_applied_voltage_v - self._r * s.main_current_a
        if self._update(z, h, z_pred, self._r_volt + q_gap):
            self.stats['voltage_updates'] += 1
        else:
            self.stats['voltage_rejected'] += 1

    def _still(self, s: SensorSample) -> None:
        """The encoder is silent (standing still, dropped out): run the filter up to the sample time."""
        self._advance(self._clock.device_time(s.t_s))
        if self._t - self._t_enc > STILL_S:
            # silence is a measurement: the angle is still that of the last event
            if self._update(motor_angle_rad(s.encoder_count), [1.0, 0.0, 0.0], self._x[0], self._r_enc):
                self.stats['encoder_still'] += 1

    # -- the estimator interface ---------------------------------------------------------------------
    def update(self, s: SensorSample) -> StateEstimate:
        dt = None if self._t_sample is None else s.t_s - self._t_sample
        u = self.model.drive_torque(s.main_current_a, s.storage_current_a)
        saturated = max(abs(s.main_current_a), abs(s.storage_current_a)) >= self._current_range_a
        # a saturated sensor only says the current is beyond its range: the torque input is then uncertain
        self._input_sigma_a = SATURATED_SIGMA_A if saturated else self._sigma_i
        if saturated:
            self.stats['current_saturated'] += 1
        if self._x is None or (dt is not None and dt > self._reset_gap_s):
            self._start(s, u)
        else:
            self._torque.note(self._clock.device_time(s.t_s), u)
            new_event = self._encoder(s)
            if not new_event and self._clock.device_time(s.t_s) - self._t > HOLD_S:
                self._still(s)
            if self._use_voltage and abs(s.main_current_a) < self._voltage_max_current_a:
                self._voltage(s)
        if dt is None or dt >= 0.0:
            self._t_sample = s.t_s
        return self._estimate(s, dt if dt is not None else 0.0)

    def _estimate(self, s: SensorSample, dt: float) -> StateEstimate:
        step = max(dt, 0.0)
        i_main = self._main_i.update(s.main_current_a, step)
        i_storage = self._storage_i.update(s.storage_current_a, step)
        v_batt = self._battery.update(s.battery_voltage_v, step)
        # the state at the sample time (the filter itself stays at its last measurement's time)
        t_dev = self._clock.device_time(s.t_s)
        phi, gamma = self._shaft.transition(t_dev - self._t)
        u = self._torque.mean(self._t, t_dev) / self._J
        x = self._x
        theta, omega, tension_state = (phi[i][0] * x[0] + phi[i][1] * x[1] + phi[i][2] * x[2] + gamma[i] * u
                                       for i in range(3))
        k = self._k
        omega_dot = (self.model.drive_torque(i_main, i_storage) + tension_state / k - self._b * omega) / self._J
        speed = omega / k
        tension = max(0.0, tension_state)
        p_mech = mech_power_w(tension, speed)
        p_elec = elec_power_generated_w(s.main_applied_voltage_v, i_main)
        valid, e_mech, e_elec = self._energy.update(s.t_s, p_mech, p_elec, self._valid())
        self.stats['power_faults'] = self._energy.power_faults
        return StateEstimate(
            t_s=s.t_s, estimator=self.name, cable_length_m=theta / k, cable_speed_mps=speed,
            cable_accel_mps2=omega_dot / k, motor_speed_radps=omega, tension_n=tension, main_current_a=i_main,
            storage_current_a=i_storage, battery_voltage_v=v_batt, main_applied_voltage_v=s.main_applied_voltage_v,
            storage_applied_voltage_v=s.storage_applied_voltage_v, mech_power_w=p_mech,
            elec_power_generated_w=p_elec, mech_energy_j=e_mech, elec_energy_generated_j=e_elec,
            valid=valid)

    def _valid(self) -> bool:
        still = self.stats['encoder_still'] >= 2 and self._t - self._t_enc > STILL_S   # silence: < 1 count/STILL_S
        if not self._convergence.check(self._P[1][1], self._P[2][2], still):
            return False
        return still or (self.stats['encoder_updates'] >= 2 and self._P[1][1] < self._valid_sigma2)
