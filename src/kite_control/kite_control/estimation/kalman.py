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
definite. Plain floats, no random numbers and no clock: the same samples give the same estimates bit for bit.
"""
from __future__ import annotations

import math
from collections import deque
from typing import List, Optional, Tuple

import numpy as np

from kite_common.params import ParamSpec
from kite_control.estimation.base import SensorSample, StateEstimate
from kite_control.estimation.energy import EnergyMeter, elec_power_generated_w, mech_power_w
from kite_control.estimation.lag_filter import LagFilter
from kite_control.estimation.winch_model import ShaftModel, motor_angle_rad
from kite_model.phidgets import COUNTS_PER_REV
from kite_model.winch import THESIS_WINCH, WinchParams

COUNT_RAD = 2.0 * math.pi / COUNTS_PER_REV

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
]

SATURATED_SIGMA_A = 15.0       # uncertainty of a current beyond the sensor's range (up to the Sabertooth's 50 A)
MAX_SPEED_JUMP_RADPS = 400.0   # a speed step up to this (2.5 m/s of cable) is taken as real, not a glitch
COUNT_INTERVAL_S = 0.008       # the encoder's event interval (1047: 8 ms)
REINIT_AFTER_REJECTS = 5       # consecutive rejected encoder events: the count jumped, start again from it
HOLD_S = 0.03                  # no new encoder event for this long: run the filter up to the sample time
STILL_S = 0.1                  # silent this long: the shaft has not moved a count (the 1047 reports every change)
CLOCK_LEAK_S_PER_S = 1e-4      # the device-to-receive clock offset may rise this fast (100 ppm clock drift);
#                                a 0.1 ms error in an event's time is 0.02 rad at 200 rad/s: keep it small
INIT_SPEED_SIGMA_RADPS = 50.0
INIT_TENSION_SIGMA_N = 150.0

Mat = List[List[float]]


def _ab(a: Mat, b: Mat) -> Mat:
    return [[a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j] for j in range(3)] for i in range(3)]




def _f12(a: float, dt: float) -> Tuple[float, float]:
    """f1 = int_0^dt e^{-a s} ds, f2 = int_0^dt f1(s) ds (valid for negative dt: propagation backwards)."""
    if abs(a * dt) < 1e-4:
        return dt - a * dt * dt / 2.0, dt * dt / 2.0 - a * dt ** 3 / 6.0 + a * a * dt ** 4 / 24.0
    f1 = -math.expm1(-a * dt) / a
    return f1, (dt - f1) / a


class KalmanEstimator:
    name = 'kalman'

    def __init__(self, winch: WinchParams = THESIS_WINCH, encoder_noise_counts: float = 0.5,
                 current_noise_a: float = 0.3, current_range_a: float = 37.0,
                 voltage_max_current_a: float = 24.0, torque_noise_nm_sqrts: float = 0.02,
                 tension_walk_n_per_sqrts: float = 1000.0, voltage_noise_v: float = 1.0, gate_sigma: float = 6.0,
                 max_late_s: float = 0.25, reset_gap_s: float = 1.0, current_tau_s: float = 0.02,
                 battery_tau_s: float = 0.5, storage_coupled: bool = True, valid_speed_sigma_radps: float = 20.0):
        self.winch = winch
        self.model = mod = ShaftModel.from_winch(winch, storage_coupled)
        self._J, self._kt, self._kst, self._ke, self._b, self._r = (mod.inertia, mod.k_t, mod.k_st, mod.k_e,
                                                                    mod.friction, mod.resistance)
        self._k = mod.k
        self._a = self._b / self._J          # 1/s, viscous decay of the speed
        self._c = 1.0 / (self._k * self._J)  # rad/s^2 per N of tension
        # encoder: uniform quantisation (q^2/12) plus extra noise
        self._r_enc = COUNT_RAD ** 2 / 12.0 + (encoder_noise_counts * COUNT_RAD) ** 2
        self._sigma_i = self._input_sigma_a = current_noise_a
        self._current_range_a = current_range_a
        self._voltage_max_current_a = voltage_max_current_a
        self._q_w = (torque_noise_nm_sqrts / self._J) ** 2
        self._q_t = tension_walk_n_per_sqrts ** 2
        self._use_voltage = voltage_noise_v > 0.0
        self._r_volt = voltage_noise_v ** 2 + (self._r * current_noise_a) ** 2
        self._gate2 = gate_sigma ** 2
        self._max_late_s = max_late_s
        self._reset_gap_s = reset_gap_s
        self._valid_sigma2 = valid_speed_sigma_radps ** 2
        self._main_i = LagFilter(current_tau_s)
        self._storage_i = LagFilter(current_tau_s)
        self._battery = LagFilter(battery_tau_s)
        self._energy = EnergyMeter()
        self.reset()

    # -- bookkeeping ---------------------------------------------------------------------------------
    def reset(self) -> None:
        self._x: Optional[List[float]] = None
        self._P: Optional[Mat] = None
        self._t: Optional[float] = None          # the filter's time, on the encoder's device clock, s
        self._t_sample: Optional[float] = None   # the last sample's time, s
        self._last_analog = None
        self._ua: Optional[Tuple[float, float]] = None        # latest drive torque reading (device time, N m)
        self._ua_prev: Optional[Tuple[float, float]] = None   # the one before it
        self._offset: Optional[float] = None      # receive time - device time of encoder events, s
        self._offset_t: Optional[float] = None
        self._recent_events: deque = deque(maxlen=16)
        self._rejects = 0
        self._dropped_in_row = 0
        self.stats = {'encoder_updates': 0, 'encoder_repeats': 0, 'encoder_late': 0, 'encoder_dropped_late': 0,
                      'encoder_rejected': 0, 'voltage_updates': 0, 'voltage_rejected': 0, 'reinits': 0,
                      'current_saturated': 0, 'encoder_jumps': 0, 'encoder_still': 0}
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

    # -- model (3x3 in plain floats: a tenth of numpy's per-call cost at this size) ----------------------
    def _transition(self, dt: float) -> Tuple[Mat, List[float]]:
        """Phi and the input column (per unit of drive torque / J) of the exact discretisation over dt."""
        f1, f2 = _f12(self._a, dt)
        e = 1.0 - self._a * f1
        c = self._c
        return [[1.0, f1, c * f2], [0.0, e, c * f1], [0.0, 0.0, 1.0]], [f2, f1, 0.0]

    def _process_noise(self, dt: float, gamma: List[float]) -> Mat:
        c, qw, qt = self._c, self._q_w, self._q_t
        d2, d3 = dt * dt, dt * dt * dt
        d4, d5 = d3 * dt, d3 * d2
        qi = (self._input_sigma_a ** 2) * (self._kt ** 2 + self._kst ** 2) / (self._J * self._J)
        g0, g1 = gamma[0], gamma[1]   # current sensor noise of both drives, held over the step
        q00 = qw * d3 / 3.0 + qt * c * c * d5 / 20.0 + qi * g0 * g0
        q01 = qw * d2 / 2.0 + qt * c * c * d4 / 8.0 + qi * g0 * g1
        q11 = qw * dt + qt * c * c * d3 / 3.0 + qi * g1 * g1
        q02, q12, q22 = qt * c * d3 / 6.0, qt * c * d2 / 2.0, qt * dt
        return [[q00, q01, q02], [q01, q11, q12], [q02, q12, q22]]

    def _predict(self, dt: float, torque_nm: float) -> None:
        phi, gamma = self._transition(dt)
        u = torque_nm / self._J
        x0, x1, x2 = self._x
        a01, a02, a11, a12 = phi[0][1], phi[0][2], phi[1][1], phi[1][2]
        self._x = [x0 + a01 * x1 + a02 * x2 + gamma[0] * u, a11 * x1 + a12 * x2 + gamma[1] * u, x2]
        # Phi P Phi^T + Q, written out for Phi = [[1, a01, a02], [0, a11, a12], [0, 0, 1]] (upper triangle)
        (p00, p01, p02), (_, p11, p12), (_, _, p22) = self._P
        m00 = p00 + a01 * p01 + a02 * p02
        m01 = p01 + a01 * p11 + a02 * p12
        m02 = p02 + a01 * p12 + a02 * p22
        m11 = a11 * p11 + a12 * p12
        m12 = a11 * p12 + a12 * p22
        q = self._process_noise(dt, gamma)
        n00 = m00 + a01 * m01 + a02 * m02 + q[0][0]
        n01 = a11 * m01 + a12 * m02 + q[0][1]
        n02 = m02 + q[0][2]
        n11 = a11 * m11 + a12 * m12 + q[1][1]
        n12 = m12 + q[1][2]
        n22 = p22 + q[2][2]
        self._P = [[n00, n01, n02], [n01, n11, n12], [n02, n12, n22]]

    def _update(self, z: float, h: List[float], z_pred: float, r: float, gate: bool = True) -> bool:
        """Scalar update in Joseph form; False (and no change) if the innovation fails the gate."""
        p = self._P
        ph = [p[i][0] * h[0] + p[i][1] * h[1] + p[i][2] * h[2] for i in range(3)]
        s = h[0] * ph[0] + h[1] * ph[1] + h[2] * ph[2] + r
        nu = z - z_pred
        if gate and nu * nu > self._gate2 * s:
            return False
        gain = [v / s for v in ph]
        self._x = [self._x[i] + gain[i] * nu for i in range(3)]
        # Joseph form (I - K h) P (I - K h)^T + K r K^T: a congruence, so rounding cannot make it indefinite;
        # the upper triangle is computed and mirrored, so it is exactly symmetric
        a = [[(1.0 if i == j else 0.0) - gain[i] * h[j] for j in range(3)] for i in range(3)]
        m = _ab(a, p)
        out = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
        for i in range(3):
            mi, gi = m[i], gain[i]
            for j in range(i, 3):
                aj = a[j]
                out[i][j] = out[j][i] = mi[0] * aj[0] + mi[1] * aj[1] + mi[2] * aj[2] + r * gi * gain[j]
        self._P = out
        return True

    def _h_dot_x(self, h: List[float]) -> float:
        x = self._x
        return h[0] * x[0] + h[1] * x[1] + h[2] * x[2]

    def _init_state(self, s: SensorSample) -> None:
        omega = (s.main_applied_voltage_v - self._r * s.main_current_a) / self._ke if self._use_voltage else 0.0
        tension = max(0.0, self.model.tension(omega, 0.0, s.main_current_a, s.storage_current_a))  # eq 3.26
        self._x = [motor_angle_rad(s.encoder_count), omega, tension]
        self._P = [[self._r_enc, 0.0, 0.0], [0.0, INIT_SPEED_SIGMA_RADPS ** 2, 0.0],
                   [0.0, 0.0, INIT_TENSION_SIGMA_N ** 2]]
        self._recent_events.clear()
        self._recent_events.append((s.encoder_event_time_s, s.encoder_count))
        self._t = self._t_enc = s.encoder_event_time_s
        self._offset, self._offset_t = s.t_s - s.encoder_event_time_s, s.t_s
        self._dropped_in_row = 0
        self._rejects = 0

    # -- measurements --------------------------------------------------------------------------------
    def _device_time(self, s: SensorSample) -> float:
        """The sample's receive time on the device clock (what the analog readings and the output refer to)."""
        return s.t_s - self._offset

    def _note_torque(self, t_dev: float, torque_nm: float) -> None:
        """A new current reading: the drive torque is interpolated between readings, so that events
        received after the reading (in a batch) are predicted with the torque of their own time."""
        if self._ua is not None and torque_nm == self._ua[1]:
            return
        if self._ua is not None and t_dev - self._ua[0] > 2.0 * HOLD_S:
            self._ua_prev = (t_dev - COUNT_INTERVAL_S, self._ua[1])   # held, then one interval to change
        else:
            self._ua_prev = self._ua
        self._ua = (t_dev, torque_nm)

    def _torque_at(self, t: float) -> float:
        t1, u1 = self._ua
        if self._ua_prev is None or t >= t1:
            return u1
        t0, u0 = self._ua_prev
        if t <= t0 or t1 <= t0:
            return u0
        return u0 + (u1 - u0) * (t - t0) / (t1 - t0)

    def _mean_torque(self, t_a: float, t_b: float) -> float:
        return 0.5 * (self._torque_at(t_a) + self._torque_at(t_b))

    def _advance(self, t_to: float) -> None:
        """Predict the filter forward to t_to; the torque over the step as the mean of its two ends."""
        dt = t_to - self._t
        if dt > 0.0:
            self._predict(dt, self._mean_torque(self._t, t_to))
            self._t = t_to

    def _encoder(self, s: SensorSample) -> bool:
        """Use the sample's encoder event; True if it was a new one."""
        event = (s.encoder_event_time_s, s.encoder_count)
        if event in self._recent_events:
            self.stats['encoder_repeats'] += 1   # the same event again: no new information
            return False
        self._recent_events.append(event)
        # device time -> receive clock: the lower envelope of receive minus device time (the least delayed
        # event is taken as on time), allowed to creep up slowly in case the two clocks run at different rates
        off = s.t_s - s.encoder_event_time_s
        self._offset += CLOCK_LEAK_S_PER_S * max(0.0, s.t_s - self._offset_t)
        if off < self._offset:
            self._offset = off
        self._offset_t = s.t_s
        t_event = s.encoder_event_time_s
        self._dropped_in_row = 0 if t_event >= self._t - self._max_late_s else self._dropped_in_row
        z = motor_angle_rad(s.encoder_count)
        if t_event >= self._t:
            self._advance(t_event)   # in order: the filter runs on the events' own times
            h, z_pred, r = [1.0, 0.0, 0.0], self._x[0], self._r_enc
        else:
            late_s = self._t - t_event
            if late_s > self._max_late_s:
                self.stats['encoder_dropped_late'] += 1
                self._dropped_in_row += 1
                if self._dropped_in_row >= REINIT_AFTER_REJECTS:
                    self.stats['reinits'] += 1   # the device clock went back (a reset): start again from it
                    self._init_state(s)
                return True
            # an event older than the filter's time: the angle then, referred back through the model, with
            # the process noise over the gap added to its variance (the state now already saw that gap)
            self.stats['encoder_late'] += 1
            phi, gamma = self._transition(-late_s)
            h = phi[0]
            z_pred = self._h_dot_x(h) + gamma[0] * self._mean_torque(t_event, self._t) / self._J
            r = self._r_enc + self._process_noise(late_s, self._transition(late_s)[1])[0][0]
        if self._update(z, h, z_pred, r):
            self.stats['encoder_updates'] += 1
            self._rejects = 0
            self._t_enc = max(self._t_enc, t_event)
            return True
        # too far from the prediction. A speed step the model cannot make (the tether snapping taut after
        # slack: the sim's inelastic jerk) shows as a plausible speed change since the last good event: widen
        # the speed and tension uncertainty and take the measurement. Anything bigger is rejected.
        since = max(t_event - self._t_enc, COUNT_INTERVAL_S)
        jump = abs(z - z_pred) / since
        if t_event >= self._t and jump <= MAX_SPEED_JUMP_RADPS:
            self._P[0][0] += (z - z_pred) ** 2
            self._P[1][1] += (2.0 * jump) ** 2
            self._P[2][2] += INIT_TENSION_SIGMA_N ** 2
            self._update(z, h, z_pred, r, gate=False)
            self.stats['encoder_jumps'] += 1
            self._rejects = 0
            self._t_enc = t_event
            return True
        self.stats['encoder_rejected'] += 1
        self._rejects += 1
        if self._rejects >= REINIT_AFTER_REJECTS:
            self.stats['reinits'] += 1
            self._init_state(s)
        return True

    def _voltage(self, s: SensorSample) -> None:
        """V - R i = K_e omega at the sample time (eq 3.24), once per distinct analog reading."""
        key = (s.main_applied_voltage_v, s.main_current_a, s.storage_current_a)
        if key == self._last_analog:
            return
        self._last_analog = key
        t_dev = self._device_time(s)
        gap = t_dev - self._t
        phi, gamma = self._transition(gap)
        ke = self._ke
        h = [ke * phi[1][0], ke * phi[1][1], ke * phi[1][2]]
        z_pred = self._h_dot_x(h) + ke * gamma[1] * self._mean_torque(self._t, t_dev) / self._J
        r = self._r_volt + (ke * ke * self._process_noise(abs(gap), gamma)[1][1] if gap else 0.0)
        z = s.main_applied_voltage_v - self._r * s.main_current_a
        if self._update(z, h, z_pred, r):
            self.stats['voltage_updates'] += 1
        else:
            self.stats['voltage_rejected'] += 1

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
            if self._x is not None:
                self.stats['reinits'] += 1
            self._init_state(s)
            self._last_analog = None
            self._ua = self._ua_prev = None
            self._note_torque(self._t, u)
        else:
            self._note_torque(self._device_time(s), u)
            new_event = self._encoder(s)
            if not new_event and self._device_time(s) - self._t > HOLD_S:
                self._advance(self._device_time(s))   # the encoder is silent (standing still, dropped out)
                if self._t - self._t_enc > STILL_S:
                    # silence is a measurement: the angle is still that of the last event (a winch standing
                    # before launch becomes a valid estimate; a dropout while moving is the driver's trip)
                    if self._update(motor_angle_rad(s.encoder_count), [1.0, 0.0, 0.0], self._x[0], self._r_enc):
                        self.stats['encoder_still'] += 1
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
        t_dev = self._device_time(s)
        phi, gamma = self._transition(t_dev - self._t)
        u = self._mean_torque(self._t, t_dev) / self._J
        x = self._x
        theta, omega, tension_state = (phi[i][0] * x[0] + phi[i][1] * x[1] + phi[i][2] * x[2] + gamma[i] * u
                                       for i in range(3))
        k = self._k
        omega_dot = (self.model.drive_torque(i_main, i_storage) + tension_state / k - self._b * omega) / self._J
        speed = omega / k
        tension = max(0.0, tension_state)
        p_mech = mech_power_w(tension, speed)
        p_elec = elec_power_generated_w(s.main_applied_voltage_v, i_main)
        e_mech, e_elec = self._energy.update(s.t_s, p_mech, p_elec)
        return StateEstimate(
            t_s=s.t_s, estimator=self.name, cable_length_m=theta / k, cable_speed_mps=speed,
            cable_accel_mps2=omega_dot / k, motor_speed_radps=omega, tension_n=tension, main_current_a=i_main,
            storage_current_a=i_storage, battery_voltage_v=v_batt, main_applied_voltage_v=s.main_applied_voltage_v,
            storage_applied_voltage_v=s.storage_applied_voltage_v, mech_power_w=p_mech,
            elec_power_generated_w=p_elec, mech_energy_j=e_mech, elec_energy_generated_j=e_elec,
            valid=self._valid())

    def _valid(self) -> bool:
        if self.stats['encoder_updates'] >= 2 and self._P[1][1] < self._valid_sigma2:
            return True
        # standing still: the silence itself bounds the speed to under a count per STILL_S, whatever the
        # model's (gust-tuned) speed variance says
        return self.stats['encoder_still'] >= 2 and self._t - self._t_enc > STILL_S
