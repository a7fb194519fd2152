"""Winch parameter identification from a recorded test, the way thesis Chapter 9 does it.

- steady-state regression for R and K_e: the electrical equilibrium R i = V - K_e omega (eq 9.2),
  least squares with no offset (the thesis fitted the load-test line, eq 9.3-9.4);
- torque regression for K_t and b: the torque equilibrium T_m = K_t i - b omega (eq 9.2) on the
  settled part of each step, Excel's LINEST with zero offset (eq 9.5). The load torque is the
  tether's, T / k; with no tension signal (the no-load test) K_t cannot be told apart from J and b,
  so K_t = K_e (SI) is assumed and only b is regressed — reported as such;
- output-error fit for J (9.1-9.2): simulate J omega' = K_t (V - K_e omega)/R - b omega + T/k
  (eq 9.1, quasi-static current: the thesis found L irrelevant at these time scales) from the
  recorded voltage and pick the J that best matches the recorded speed.
Each fit comes with R^2 and the RMS of its residual.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, List, Optional

import numpy as np


@dataclass
class WinchRecord:
    t_s: np.ndarray
    voltage_v: np.ndarray        # applied main-drive voltage, + pay-out
    current_a: np.ndarray        # main current, + pay-out
    speed_radps: np.ndarray      # motor speed, + pay-out
    # external force on the cable at the capstan, N, + pay-out: the tether tension plus any other
    # drive on the same cable (the storage drum); None for the no-load test
    tension_n: Optional[np.ndarray] = None


@dataclass
class Identified:
    resistance_ohm: float
    k_e_vs_per_rad: float
    k_t_nm_per_a: float
    friction_nms_per_rad: float
    inertia_kgm2: float
    quality: Dict[str, Dict[str, float]] = field(default_factory=dict)
    notes: List[str] = field(default_factory=list)

    def as_dict(self) -> dict:
        return {'resistance_ohm': self.resistance_ohm, 'k_e_vs_per_rad': self.k_e_vs_per_rad,
                'k_t_nm_per_a': self.k_t_nm_per_a, 'friction_nms_per_rad': self.friction_nms_per_rad,
                'inertia_kgm2': self.inertia_kgm2, 'quality': self.quality, 'notes': self.notes}


def _r2(y: np.ndarray, fit: np.ndarray) -> float:
    ss = float(np.sum((y - np.mean(y)) ** 2))
    return 1.0 - float(np.sum((y - fit) ** 2)) / ss if ss > 0 else float('nan')


def _quality(y: np.ndarray, fit: np.ndarray) -> Dict[str, float]:
    return {'r2': _r2(y, fit), 'rms_residual': float(np.sqrt(np.mean((y - fit) ** 2))), 'samples': int(len(y))}


def settled_mask(t_s: np.ndarray, voltage_v: np.ndarray, settle_s: float, step_v: float = 0.25) -> np.ndarray:
    """True where the voltage has not stepped (by more than step_v: battery sag moves it a little
    all the time) for settle_s, so the motor is at equilibrium."""
    changed = np.concatenate([[True], np.abs(np.diff(voltage_v)) > step_v])
    last_change = np.maximum.accumulate(np.where(changed, t_s, -np.inf))
    return (t_s - last_change) >= settle_s


def electrical_regression(v, i, w):
    """eq 9.2: V = R i + K_e omega -> (R, K_e, quality)."""
    a = np.column_stack([i, w])
    (r, ke), *_ = np.linalg.lstsq(a, v, rcond=None)
    return float(r), float(ke), _quality(v, a @ np.array([r, ke]))


def torque_regression(i, w, load_nm: Optional[np.ndarray], k_e: float):
    """eq 9.2 at equilibrium: K_t i - b omega + T/k = 0 -> (K_t, b, quality, assumed K_t?)."""
    if load_nm is not None and np.ptp(load_nm) > 1e-3:
        a = np.column_stack([i, -w])
        (kt, b), *_ = np.linalg.lstsq(a, -load_nm, rcond=None)
        return float(kt), float(b), _quality(-load_nm, a @ np.array([kt, b])), False
    torque = k_e * i  # K_t = K_e assumed: the motor torque K_t i balances friction b omega
    b = float(np.dot(torque, w) / np.dot(w, w))
    return k_e, b, _quality(torque, b * w), True


def simulate_speed(t_s, v, load_nm, r, ke, kt, b, j, w0: float) -> np.ndarray:
    """eq 9.1 with quasi-static current, integrated exactly for inputs held between samples."""
    a = -(kt * ke / r + b) / j
    w = np.empty_like(t_s)
    w[0] = w0
    dt = np.diff(t_s)
    ead = np.exp(a * dt)
    u = (kt * v[:-1] / r + load_nm[:-1]) / j
    for n in range(len(dt)):
        w[n + 1] = ead[n] * w[n] + (ead[n] - 1.0) / a * u[n]
    return w


def fit_inertia(t_s, v, w, load_nm, r, ke, kt, b, lo: float = 1e-6, hi: float = 1.0):
    """Output-error fit: golden-section search on log J of the RMS speed error."""
    def cost(log_j):
        sim = simulate_speed(t_s, v, load_nm, r, ke, kt, b, math.exp(log_j), float(w[0]))
        return float(np.mean((sim - w) ** 2))
    g = (math.sqrt(5) - 1) / 2
    x0, x1 = math.log(lo), math.log(hi)
    c, d = x1 - g * (x1 - x0), x0 + g * (x1 - x0)
    fc, fd = cost(c), cost(d)
    while x1 - x0 > 1e-4:
        if fc < fd:
            x1, d, fd = d, c, fc
            c = x1 - g * (x1 - x0)
            fc = cost(c)
        else:
            x0, c, fc = c, d, fd
            d = x0 + g * (x1 - x0)
            fd = cost(d)
    j = math.exp((x0 + x1) / 2)
    sim = simulate_speed(t_s, v, load_nm, r, ke, kt, b, j, float(w[0]))
    return j, _quality(w, sim)


def delayed(t_s: np.ndarray, v: np.ndarray, delay_s: float) -> np.ndarray:
    """The held input as it arrives delay_s later: v(t - delay)."""
    if delay_s <= 0:
        return v
    idx = np.searchsorted(t_s, t_s - delay_s, side='right') - 1
    return np.where(idx >= 0, v[np.clip(idx, 0, len(v) - 1)], v[0])


def fit_inertia_and_delay(t_s, v, w, load_nm, r, ke, kt, b, max_delay_s: float = 0.08, step_s: float = 0.004):
    """Output error over J and the command-to-motor delay (a servo frame, the bus): the recorded
    voltage is the one commanded, the motor gets it up to a frame later."""
    best = None
    for k in range(int(round(max_delay_s / step_s)) + 1):
        d = k * step_s
        j, q = fit_inertia(t_s, delayed(t_s, v, d), w, load_nm, r, ke, kt, b)
        if best is None or q['rms_residual'] < best[1]['rms_residual']:
            best = (j, dict(q, delay_s=d))
    return best


def identify(rec: WinchRecord, winch_ratio_per_m: float, settle_s: float = 0.5,
             max_delay_s: float = 0.0) -> Identified:
    """winch_ratio_per_m: k = GR / CR (rad of motor per m of cable), to turn tension into torque."""
    t, v, i, w = (np.asarray(x, dtype=float) for x in (rec.t_s, rec.voltage_v, rec.current_a, rec.speed_radps))
    if len(t) < 20:
        raise ValueError(f'only {len(t)} samples: too few to identify anything')
    load = (np.zeros_like(t) if rec.tension_n is None
            else np.asarray(rec.tension_n, dtype=float) / winch_ratio_per_m)  # T/k, N*m at the motor
    notes = []
    # current lags a voltage step by L/R ~ 2 ms and the sensors sample apart: skip the step samples
    steady_el = settled_mask(t, v, 0.03 + max_delay_s)
    r, ke, q_el = electrical_regression(v[steady_el], i[steady_el], w[steady_el])
    settled = settled_mask(t, v, settle_s)
    if settled.sum() < 10:
        raise ValueError(f'fewer than 10 samples settled {settle_s} s after a voltage step: hold steps longer')
    kt, b, q_tq, assumed = torque_regression(i[settled], w[settled], None if rec.tension_n is None
                                             else load[settled], ke)
    if assumed:
        notes.append('no tension signal (no-load test): K_t taken equal to K_e (SI), only b regressed')
    if max_delay_s > 0:
        j, q_j = fit_inertia_and_delay(t, v, w, load, r, ke, kt, b, max_delay_s)
    else:
        j, q_j = fit_inertia(t, v, w, load, r, ke, kt, b)
    return Identified(r, ke, kt, b, j, {'steady_state_R_Ke': q_el, 'torque_Kt_b': q_tq, 'output_error_J': q_j},
                      notes)


def speed_from_angle(t_s: np.ndarray, angle_rad: np.ndarray):
    """Speed between encoder events (the event times are irregular): midpoints and finite differences."""
    t_s, angle_rad = np.asarray(t_s, float), np.asarray(angle_rad, float)
    dt = np.diff(t_s)
    ok = dt > 0
    tm = (t_s[1:] + t_s[:-1])[ok] / 2
    return tm, (np.diff(angle_rad)[ok] / dt[ok])
