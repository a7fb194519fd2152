"""The plant: winch, battery, Sabertooth, tether, glider, autopilot, wind and the Phidget sensors, composed
and integrated with fixed-step RK4 (plain Python, no rclpy).

State (one flat list for speed): the pendulum (l, l_dot, phi, phi_dot, theta, theta_dot; eq 3.21), the
attitude quaternion and body rates (eq 3.13-3.15), the winch cable (s, s_dot; s = l while taut, eq 3.28),
the two motor currents (states only with the full electrical model, eq 3.27), the autopilot's two
integrators, and the mechanical and electrical energies. Inputs (pulses, set-points, faults) are held
over a step. Events are checked at every sub-step's start on the exact state (events.py).
"""
from __future__ import annotations

import math
from math import asin, atan2, cos, sin
from typing import List, Optional

from kite_model.contract import SIM_FAULTS
from kite_sim import events as ev
from kite_sim.aerodynamics import RHO_KG_M3, aero_body
from kite_sim.autopilot import surfaces
from kite_sim.battery import terminal_voltage_for_power
from kite_sim.dc_motor import FULL
from kite_sim.glider import euler_from_quaternion, inertia_terms, normalized, quaternion_from_euler
from kite_sim.sabertooth import Channel, check_pulse, limit_voltage
from kite_sim.scenario import Scenario
from kite_sim.sensors import AnalogReading, AnalogSensors, Encoder, EncoderEvent
from kite_sim.tether import DETACHED, SLACK, TAUT, drag_at_glider, jerk_speed
from kite_sim.truth import Truth
from kite_sim.winch import WinchModel
from kite_sim.wind import Gust, Wind

G = 9.80665
EARTH_R_M = 6371000.0
L, LD, PHI, PHID, TH, THD, QW, QX, QY, QZ, P, Q, R, S, SD, IM, IS, IPI, IRI, EMECH, EELEC, ECU, EFR = range(23)
NSTATE = 23

FAULTS = SIM_FAULTS
DEFAULT_SAG_V = 5.0                 # battery_sag with value 0: ~20 % of 25 V
DEFAULT_STALL_PITCH_RAD = 0.7       # stall fault with value 0: pitch up 40 deg
OVERSPEED_FACTOR = 1.3              # storage_overspeed with value 0: 1.3 x its 12 V free speed
BROKEN_WIRE_RATIO = 0.0             # sensor_wire with value 0: a broken signal wire; the InterfaceKit input's
#                                     pull-down reads ~0 V (assumed: the Phidgets pages give no figure)
MIN_DISTANCE_M = 1.0                # glider closer than this to the winch: it hit the winch (crash)


class Plant:
    def __init__(self, scenario: Scenario, aero: bool = True):
        self.scenario = sc = scenario
        self.glider = sc.glider_params()
        self.inertia = inertia_terms(self.glider)
        self.winch = WinchModel.from_params(sc.winch_params(), storage=bool(sc.raw['winch']['storage_drum']))
        self.battery = sc.battery_params()
        sab = sc.sabertooth_params()
        self.main_ch, self.storage_ch = Channel(sab), Channel(sab)
        self.wind = Wind(sc.wind_params())
        self.gains = sc.autopilot_gains()
        self.encoder = Encoder()
        self.analog_sensors = AnalogSensors(sc.analog_params())
        self.aero_on = aero
        raw = sc.raw
        self.step_s = float(raw['sim']['step_s'])
        self.full_electrical = raw['sim']['motor_model'] == FULL
        self.cable_kpm = float(raw['tether']['cable_kg_per_m'])
        self.cable_cd = float(raw['tether']['drag_coefficient'])
        self.cable_d = float(raw['tether']['diameter_m'])
        wm, bat = self.winch, self.battery
        mm, ms = wm.params.main, wm.params.storage
        # flat constants for the hot loop (_deriv)
        self._c = (wm.k, wm.ks, mm.k_e_vs_per_rad, ms.k_e_vs_per_rad, mm.resistance_ohm, ms.resistance_ohm,
                   mm.inductance_h, ms.inductance_h, wm.force_per_a, wm.storage_force_per_a, wm.damping,
                   mm.friction_nms_per_rad * wm.k * wm.k, wm.mass_kg, wm.has_storage, bat.resistance_ohm,
                   bat.ocv_v, bat.min_v, self.glider.mass_kg, self.cable_kpm)
        g = raw['glider']
        self.flap_rad, self.spoiler = float(g['flap_rad']), float(g['spoiler'])
        self.pitch_sp = math.radians(float(g['pitch_setpoint_deg']))
        self.yaw_sp = 0.0                          # into the wind: the wind blows towards South
        self.ground_pitch_max = math.radians(float(g['ground_pitch_max_deg']))
        site = raw['site']
        self.lat0, self.lon0, self.alt0 = float(site['lat_deg']), float(site['lon_deg']), float(site['alt_m'])
        self.log = ev.EventLog()
        self.faults = 0
        self._fault_until = {}
        self.sag_v = 0.0
        self.stall_pitch: Optional[float] = None
        self.storage_slip: Optional[float] = None  # overspeed: storage motor speed while slipping
        self.main_pulse = self.storage_pulse = float('nan')
        self.pulse_time: Optional[float] = None
        self.engaged = False
        self.t = 0.0
        self.winch_locked = False
        self.drum_jammed = False            # drum_jam fault: the capstan cannot turn (independent of lock_winch)
        self.wire_ratio: Optional[float] = None   # sensor_wire fault: what the main 1122's input reads
        self._aux = None
        self._k1, self._k1_inputs = None, None
        self._ground_start(float(g['ground_length_m']))
        if raw['sim']['start'] == 'airborne':
            self.launch_airborne()
            self.log = ev.EventLog()   # it never was on the ground

    # ---------------------------------------------------------------- set-up
    def _ground_start(self, length_m: float) -> None:
        x = [0.0] * NSTATE
        x[L], x[TH] = length_m, math.pi / 2.0
        x[QW], x[QX], x[QY], x[QZ] = quaternion_from_euler(0.0, 0.0, self.yaw_sp)
        x[S] = length_m
        self.x = x
        self.on_ground, self.launched, self.crashed = True, False, False
        self.tether = TAUT
        self.log.set(self.t, ev.EVENT_ON_GROUND, True)
        self.encoder.reset_to(self.winch.k * x[S], self.t)
        self._aux = None

    def launch_airborne(self) -> None:
        """Put the glider in the air on a taut tether (for demos): scenario glider.airborne_*; at rest in
        the ground frame, at the pitch set-point, heading into the wind."""
        g = self.scenario.raw['glider']
        x = [0.0] * NSTATE
        x[L] = x[S] = float(g['airborne_length_m'])
        x[TH] = math.radians(float(g['airborne_theta_deg']))
        x[QW], x[QX], x[QY], x[QZ] = quaternion_from_euler(0.0, self.pitch_sp, self.yaw_sp)
        x[EMECH], x[EELEC] = self.x[EMECH], self.x[EELEC]
        self.x = x
        self.on_ground, self.launched, self.crashed = False, True, False
        if self.tether != DETACHED:
            self.tether = TAUT
        for bit in (ev.EVENT_ON_GROUND, ev.EVENT_SLACK, ev.EVENT_CRASH):
            self.log.set(self.t, bit, False)
        self.encoder.reset_to(self.winch.k * x[S], self.t)
        self._aux = None

    # ---------------------------------------------------------------- inputs
    def set_pulses(self, main_us: Optional[float], storage_us: Optional[float]) -> None:
        """Sabertooth R/C inputs, us; (None, None): pulses stop (its timeout then stops the motors)."""
        m = check_pulse('main', main_us)
        s = check_pulse('storage', storage_us)
        before = (self.main_ch.pulse_us, self.main_ch.lost_at_s, self.storage_ch.pulse_us, self.storage_ch.lost_at_s)
        self.main_ch.set_pulse(self.t, m)
        self.storage_ch.set_pulse(self.t, s)
        if before != (self.main_ch.pulse_us, self.main_ch.lost_at_s, self.storage_ch.pulse_us,
                      self.storage_ch.lost_at_s):
            self._aux = None
        self.engaged = m is not None or s is not None
        if m is not None:
            self.main_pulse = m
        if s is not None:
            self.storage_pulse = s
        self.pulse_time = self.t

    def set_pitch_setpoint(self, rad: float) -> None:
        v = float(rad)
        if not math.isfinite(v) or abs(v) > math.radians(60):
            raise ValueError(f'pitch set-point {rad!r} rad is not in [-60, 60] deg')
        if v != self.pitch_sp:
            self.pitch_sp, self._aux = v, None

    def set_spoiler(self, fraction: float) -> None:
        v = float(fraction)
        if not 0.0 <= v <= 1.0:
            raise ValueError(f'spoiler {fraction!r} is not in [0, 1]')
        self.spoiler, self._aux = v, None

    def set_flap(self, rad: float) -> None:
        v = float(rad)
        if not -0.5 <= v <= 0.5:
            raise ValueError(f'flap {rad!r} rad is not in [-0.5, 0.5]')
        self.flap_rad, self._aux = v, None

    def lock_winch(self, locked: bool = True) -> None:
        """Hold the cable at its present length (a fixed tether, for tests): winch speed 0."""
        self.winch_locked = bool(locked)
        if locked:
            self.x[LD] = self.x[SD] = 0.0
        self._aux = None

    def energies(self) -> dict:
        """Integrated energies, J: mechanical work of the tension on the winch (+ generating), electrical
        energy generated by both drives, copper and friction losses, and the winch's stored energy now."""
        x = self.x
        stored = self.winch.stored_energy_j(x[SD], x[IM], x[IS], with_inductance=self.full_electrical)
        return {'mech_in_j': x[EMECH], 'elec_generated_j': x[EELEC], 'copper_loss_j': x[ECU],
                'friction_loss_j': x[EFR], 'winch_stored_j': stored}

    def release_cable(self) -> bool:
        """Release the cable at the glider; False if it was already detached."""
        was = self.tether != DETACHED
        self._detach()
        return was

    def _detach(self) -> None:
        self.tether, self._aux = DETACHED, None
        self.log.set(self.t, ev.EVENT_RELEASED, True)
        self.log.set(self.t, ev.EVENT_SLACK, False)

    def inject_fault(self, name: str, active: bool, value: float = 0.0, duration_s: float = 0.0) -> int:
        """Inject or clear a fault (SimFault.srv names); returns the active fault bits."""
        if name not in FAULTS:
            raise ValueError(f'unknown fault {name!r}; known: {", ".join(FAULTS)}')
        value, duration_s = float(value), float(duration_s)
        if not (math.isfinite(value) and math.isfinite(duration_s)) or duration_s < 0:
            raise ValueError(f'fault {name}: value {value!r} and duration_s {duration_s!r} must be finite, '
                             'duration_s >= 0')
        if name == 'sensor_wire' and active and not 0.0 <= value <= 1.0:
            raise ValueError(f'fault sensor_wire: value {value!r} is not a voltage ratio the InterfaceKit can '
                             'report, [0, 1] (0: a broken wire, 1: shorted to +5 V)')
        bit = FAULTS[name]
        if active:
            self.faults |= bit
            if duration_s > 0 and name != 'gust':
                self._fault_until[name] = self.t + duration_s
        else:
            self.faults &= ~bit
            self._fault_until.pop(name, None)
        if name == 'encoder_dropout':
            self.encoder.dropout = active
        elif name == 'stuck_main_current':
            self.analog_sensors.stick_main(active)
        elif name == 'battery_sag':
            self.sag_v = (value or DEFAULT_SAG_V) if active else 0.0
        elif name == 'gust':
            if active:
                self.wind.add_gust(Gust(self.t, duration_s, value, hold=duration_s == 0))
                if duration_s > 0:
                    self._fault_until[name] = self.t + duration_s
            else:
                self.wind.remove_held()
        elif name == 'cable_break' and active:
            self._detach()
        elif name == 'stall':
            self.stall_pitch = (value or DEFAULT_STALL_PITCH_RAD) if active else None
        elif name == 'storage_overspeed':
            free = self.winch.params.storage.v_max_v / self.winch.params.storage.k_e_vs_per_rad
            self.storage_slip = -(value or OVERSPEED_FACTOR * free) if active else None
        elif name == 'drum_jam':
            self._jam(active)
        elif name == 'sensor_wire':
            self.wire_ratio = (value or BROKEN_WIRE_RATIO) if active else None
        self._aux = None
        return self.faults

    def _jam(self, jammed: bool) -> None:
        """The capstan seizes: the drum stops at once (its speed, and the glider's along a taut tether, to 0)
        and stays still; the main motor then has no back emf and draws V/R (eq 3.27 with w = 0)."""
        self.drum_jammed = bool(jammed)
        if jammed:
            self.x[SD] = 0.0
            if self.tether == TAUT:
                self.x[LD] = 0.0

    @property
    def analog_attached(self) -> bool:
        """False while the analog_detach fault holds: the InterfaceKit is off the USB (no readings reach the
        driver; the plant still computes them)."""
        return not self.faults & FAULTS['analog_detach']

    # ---------------------------------------------------------------- dynamics
    def _deriv(self, t: float, x: List[float], dm: float, ds: float, lim_m: float, lim_s: float,
               want_aux: bool = False):
        """dx/dt for the held inputs (duties dm, ds and current limits); with want_aux also the outputs."""
        ln, ld, phi, phid, th, thd, qw, qx, qy, qz, p, q, r, s, sd, im, i_s, ipi, iri = x[:19]
        (k, ks, ke_m, ke_s, rm, rs, lm, ls, fpa, fpa_s, damp_all, damp_main, mass_w, has_storage,
         rb, ocv, vmin, m_glider, kpm) = self._c
        taut = self.tether == TAUT
        # --- drives: back-emf, battery, Sabertooth current limit (eq 3.27, Figure 10.17)
        em = ke_m * k * sd
        slip = self.storage_slip
        if not has_storage:
            slip, ds = 0.0, 0.0      # no storage drum in the model (thesis Chapter 6)
        if slip is None:
            ws = ks * sd
            es = ke_s * ws
        else:
            ws, es = slip, 0.0       # slipping belt: the unloaded motor draws ~no current (taken as 0)
        e_bat = ocv - self.sag_v
        if self.full_electrical:
            vb = e_bat - rb * (dm * im + ds * i_s)
            vb = vb if vb > vmin else vmin
            vm = dm * vb
            if im >= lim_m or im <= -lim_m:
                vm = limit_voltage(vm, em, rm, lim_m)
            vs = ds * vb
            if i_s >= lim_s or i_s <= -lim_s:
                vs = limit_voltage(vs, es, rs, lim_s)
            vm = vb if vm > vb else (-vb if vm < -vb else vm)
            vs = vb if vs > vb else (-vb if vs < -vb else vs)
            dim = (vm - rm * im - em) / lm                                   # eq 3.27
            dis = (vs - rs * i_s - es) / ls if slip is None else -rs * i_s / ls
        else:
            # V_b = E - R_b (dm i_m + ds i_s) with i = (d V_b - e) / R: linear in V_b
            vb = (e_bat + rb * (dm * em / rm + ds * es / rs)) / (1.0 + rb * (dm * dm / rm + ds * ds / rs))
            vm, vs = dm * vb, ds * vb
            im = (vm - em) / rm                                              # eq 3.27, L di/dt = 0
            i_s = (vs - es) / rs if slip is None else 0.0
            limited = False
            if im > lim_m or im < -lim_m:
                vm = max(-vb, min(vb, limit_voltage(vm, em, rm, lim_m)))
                im, limited = (vm - em) / rm, True
            if i_s > lim_s or i_s < -lim_s:
                vs = max(-vb, min(vb, limit_voltage(vs, es, rs, lim_s)))
                i_s, limited = (vs - es) / rs, True
            if limited:
                vb = terminal_voltage_for_power(self.battery, vm * im + vs * i_s, self.sag_v)
            dim = dis = 0.0
        if slip is None:
            damping = damp_all
            f_w = fpa * im + fpa_s * i_s - damping * sd
        else:
            damping = damp_main      # belt slipped (or no drum): the storage motor does not pull
            f_w = fpa * im - damping * sd
        p_cu = rm * im * im + rs * i_s * i_s                                 # copper losses
        p_fr = damping * sd * sd                                             # viscous friction losses
        # --- glider
        gp, it = self.glider, self.inertia
        m = m_glider + kpm * ln                                              # eq 3.29
        cp, sp, ct, st = cos(phi), sin(phi), cos(th), sin(th)
        if self.crashed:
            dx = [0.0] * NSTATE
            sdd = 0.0 if self.drum_jammed else f_w / mass_w
            dx[S], dx[SD], dx[IM], dx[IS], dx[EELEC] = sd, sdd, dim, dis, -(vm * im + vs * i_s)
            dx[ECU], dx[EFR] = p_cu, p_fr
            aux = None
            if want_aux:
                aux = self._aux_tuple(t, x, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                                      vm, vs, im, i_s, vb, (0.0, 0.0, 0.0), 0.0, ws, True)
            return dx, aux
        # ground velocity in the pendulum frame (x downwind, z up) -> NED (x = -N, y = E, z = -D)
        a_, b_ = ln * phid, ln * thd * cp
        vx = ld * cp * st - a_ * sp * st + b_ * ct
        vy = ld * sp + a_ * cp
        vz = ld * cp * ct - a_ * sp * ct - b_ * st
        wn, we, wd = self.wind.ned(t)
        an, ae, ad = -vx - wn, vy - we, -vz - wd
        r00, r11, r22 = 1 - 2 * (qy * qy + qz * qz), 1 - 2 * (qx * qx + qz * qz), 1 - 2 * (qx * qx + qy * qy)
        r01, r02 = 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)
        r10, r12 = 2 * (qx * qy + qw * qz), 2 * (qy * qz - qw * qx)
        r20, r21 = 2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx)
        roll = atan2(r21, r22)
        pitch = asin(-r20 if -1.0 < -r20 < 1.0 else (1.0 if -r20 >= 1.0 else -1.0))
        yaw = atan2(r10, r00)
        pitch_sp = self.pitch_sp if self.stall_pitch is None else self.stall_pitch
        elev, ail, rud, dpi, dri = surfaces(self.gains, pitch_sp, pitch, roll, yaw, self.yaw_sp, q, ipi, iri)
        if self.aero_on:
            u = r00 * an + r10 * ae + r20 * ad        # air-relative velocity in body axes (R^T a)
            v = r01 * an + r11 * ae + r21 * ad
            w = r02 * an + r12 * ae + r22 * ad
            fx, fy, fz, mx, my, mz, va, alpha, beta, lift, in_range = aero_body(
                gp, u, v, w, p, q, r, elev, ail, rud, self.flap_rad, self.spoiler)
        else:
            fx = fy = fz = mx = my = mz = va = alpha = beta = lift = 0.0
            in_range = False
        fn = r00 * fx + r01 * fy + r02 * fz
        fe = r10 * fx + r11 * fy + r12 * fz
        fd = r20 * fx + r21 * fy + r22 * fz
        fpx, fpy, fpz = -fn, fe, -fd - m * G                                 # F = F_aero + [0, 0, -m g]
        if self.cable_cd > 0.0 and self.tether != DETACHED:
            cx, cy, cz = drag_at_glider(RHO_KG_M3, self.cable_cd, self.cable_d, ln, (cp * st, sp, cp * ct),
                                        (vx, vy, vz), (-wn, we, -wd))
            fpx, fpy, fpz = fpx + cx, fpy + cy, fpz + cz
        f_r = fpx * cp * st + fpy * sp + fpz * cp * ct
        f_phi = -fpx * sp * st + fpy * cp - fpz * sp * ct
        f_th = fpx * ct - fpz * st
        cent = ln * (phid * phid + thd * thd * cp * cp)                       # eq 3.21
        if taut and (self.winch_locked or self.drum_jammed):
            ldd = sdd = 0.0                                                  # fixed tether: l constant
            tension = f_r + m * cent
        elif taut:
            ldd = (f_r + m * cent + f_w) / (m + mass_w)                  # eq 3.28
            tension = f_r + m * cent - m * ldd
            sdd = ldd
        else:
            ldd = f_r / m + cent
            tension = 0.0
            sdd = 0.0 if self.drum_jammed else f_w / mass_w
        phidd = f_phi / (m * ln) - 2.0 * ld * phid / ln - thd * thd * sp * cp  # eq 3.21
        thdd = f_th / (m * ln * cp) - 2.0 * ld * thd / ln + 2.0 * phid * thd * sp / cp
        thdd_free = thdd
        if self.on_ground:
            # resting on the ground: vertical and sideways motion held by the ground; pitch only
            phidd = 0.0
            thdd = 0.0
            pd, rd = 0.0, 0.0
            qd = my * it.inv_jy
            dqw, dqx, dqy, dqz = (0.5 * (-qy * q), 0.5 * (-qz * q), 0.5 * (qw * q), 0.5 * (qx * q))
        else:
            pd = it.g1 * p * q - it.g2 * q * r + it.g3 * mx + it.g4 * mz    # eq 3.14
            qd = it.g5 * p * r - it.g6 * (p * p - r * r) + it.inv_jy * my
            rd = it.g7 * p * q - it.g1 * q * r + it.g4 * mx + it.g8 * mz
            dqw = 0.5 * (-qx * p - qy * q - qz * r)                          # eq 3.15
            dqx = 0.5 * (qw * p + qy * r - qz * q)
            dqy = 0.5 * (qw * q - qx * r + qz * p)
            dqz = 0.5 * (qw * r + qx * q - qy * p)
        p_gen = -(vm * im + vs * i_s)
        dx = [ld, ldd, phid, phidd, thd, thdd, dqw, dqx, dqy, dqz, pd, qd, rd, sd, sdd, dim, dis,
              dpi, dri, tension * sd, p_gen, p_cu, p_fr]
        aux = None
        if want_aux:
            aux = self._aux_tuple(t, x, tension, va, alpha, beta, lift, thdd_free, (wn, we, wd), (-vx, vy, -vz),
                                  vm, vs, im, i_s, vb, (elev, ail, rud), 0.0, ws, in_range,
                                  roll=roll, pitch=pitch, yaw=yaw)
        return dx, aux

    @staticmethod
    def _aux_tuple(t, x, tension, va, alpha, beta, lift, thdd_free, wind, vel, vm, vs, im, i_s, vb, surf,
                   _unused, ws, in_range, roll=None, pitch=None, yaw=None):
        if roll is None:
            roll, pitch, yaw = euler_from_quaternion(x[QW], x[QX], x[QY], x[QZ])
        return dict(t=t, tension=tension, va=va, alpha=alpha, beta=beta, lift=lift, thdd_free=thdd_free,
                    wind=wind, vel=vel, vm=vm, vs=vs, im=im, i_s=i_s, vb=vb, surf=surf, ws=ws,
                    in_range=in_range, roll=roll, pitch=pitch, yaw=yaw)

    # ---------------------------------------------------------------- stepping
    def _inputs(self):
        return (self.main_ch.duty(self.t), self.storage_ch.duty(self.t),
                self.main_ch.current_limit_a(), self.storage_ch.current_limit_a())

    def _events(self, aux) -> bool:
        """Check and apply event transitions at the present state; True if the mode changed."""
        x, t, changed = self.x, self.t, False
        if self.on_ground and aux['thdd_free'] < 0.0:
            self.on_ground, self.launched, changed = False, True, True   # lift exceeds weight: lift-off
            self.log.set(t, ev.EVENT_ON_GROUND, False)
        if not self.crashed and x[L] < MIN_DISTANCE_M:
            self.on_ground, self.launched = False, True   # pulled into the winch: treated as a crash
        if self.launched and not self.on_ground and not self.crashed:
            height = x[L] * math.cos(x[PHI]) * math.cos(x[TH])
            if height <= 0.0 or x[L] < MIN_DISTANCE_M:
                self.crashed, changed = True, True
                for i in (LD, PHID, THD, P, Q, R):
                    x[i] = 0.0
                if self.tether == TAUT:
                    self.tether = SLACK
                self.log.set(t, ev.EVENT_CRASH, True)
        if self.tether == TAUT and aux['tension'] < 0.0 and not self.crashed:
            self.tether, changed = SLACK, True
            self.log.set(t, ev.EVENT_SLACK, True)
        elif self.tether == SLACK and not self.crashed and x[L] >= x[S] and x[LD] >= x[SD]:
            m = self.glider.mass_kg + self.cable_kpm * x[L]
            mw = self.winch.mass_kg
            # a jammed drum does not give: the glider stops dead at the taut tether
            v = 0.0 if self.drum_jammed else jerk_speed(m, x[LD], mw, x[SD])
            x[EMECH] += 0.5 * mw * (v * v - x[SD] * x[SD])   # work of the impulsive tension on the winch
            x[LD] = x[SD] = v
            if self.drum_jammed:
                x[L] = x[S]      # the glider, not the seized drum, gives: no cable paid out by the catch
            else:
                x[S] = x[L]
            self.tether, changed = TAUT, True
            self.log.set(t, ev.EVENT_SLACK, False)
        stall = (not self.on_ground and not self.crashed and self.aero_on and aux['va'] < ev.STALL_AIRSPEED_MPS)
        self.log.set(t, ev.EVENT_STALL, stall)
        return changed

    def _expire_faults(self) -> None:
        for name, until in list(self._fault_until.items()):
            if self.t >= until - 1e-12:
                self.inject_fault(name, False)

    def step(self, dt_s: float) -> None:
        """Advance by dt_s with RK4 sub-steps no longer than the scenario's sim.step_s."""
        dt = float(dt_s)
        if not math.isfinite(dt) or dt <= 0.0:
            raise ValueError(f'step dt_s {dt_s!r} must be a positive number of seconds')
        n = max(1, math.ceil(dt / self.step_s - 1e-9))
        h = dt / n
        for _ in range(n):
            self._substep(h)

    def _substep(self, h: float) -> None:
        if self._fault_until:
            self._expire_faults()
        t, f = self.t, self._deriv
        inp = self._inputs()
        if self._aux is not None and self._k1_inputs == inp:
            k1, aux = self._k1, self._aux      # truth() already evaluated this state with these inputs
        else:
            k1, aux = f(t, self.x, *inp, True)
        if self._events(aux):
            k1, aux = f(t, self.x, *inp, True)
        x = self.x
        h2 = 0.5 * h
        x2 = [a + h2 * b for a, b in zip(x, k1, strict=True)]
        k2, _ = f(t + h2, x2, *inp)
        x3 = [a + h2 * b for a, b in zip(x, k2, strict=True)]
        k3, _ = f(t + h2, x3, *inp)
        x4 = [a + h * b for a, b in zip(x, k3, strict=True)]
        k4, _ = f(t + h, x4, *inp)
        h6 = h / 6.0
        xn = [a + h6 * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4, strict=True)]
        xn[QW], xn[QX], xn[QY], xn[QZ] = normalized(xn[QW], xn[QX], xn[QY], xn[QZ])
        if self.on_ground:
            self._clamp_ground_pitch(xn)
        if not self.full_electrical:
            xn[IM], xn[IS] = aux['im'], aux['i_s']   # quasi-static: keep the last currents for reference
        if self.tether == TAUT:
            xn[S], xn[SD] = xn[L], xn[LD]
        elif xn[S] < 0.0:
            xn[S], xn[SD] = 0.0, max(xn[SD], 0.0)   # all cable wound in: the drum's end stop
        self.main_ch.update_heat(h, aux['im'])
        self.storage_ch.update_heat(h, aux['i_s'])
        self._sample_encoder(t, x[S], t + h, xn[S])
        self.x, self.t, self._aux = xn, t + h, None

    def _clamp_ground_pitch(self, x: List[float]) -> None:
        _, pitch, yaw = euler_from_quaternion(x[QW], x[QX], x[QY], x[QZ])
        lo, hi = 0.0, self.ground_pitch_max
        if pitch < lo or pitch > hi:
            x[QW], x[QX], x[QY], x[QZ] = quaternion_from_euler(0.0, min(max(pitch, lo), hi), yaw)
            x[Q] = 0.0

    def _sample_encoder(self, t0: float, s0: float, t1: float, s1: float) -> None:
        """Sample the motor angle on the encoder's 8 ms grid, interpolating within the step."""
        enc, k = self.encoder, self.winch.k
        iv = enc.interval_s
        n = math.floor(t0 / iv + 1e-9) + 1
        while n * iv <= t1 + 1e-9:
            tg = n * iv
            a = (tg - t0) / (t1 - t0)
            enc.sample(tg, k * (s0 + a * (s1 - s0)))
            n += 1

    # ---------------------------------------------------------------- outputs
    def _current_aux(self):
        if self._aux is None:
            inp = self._inputs()
            self._k1, self._aux = self._deriv(self.t, self.x, *inp, True)
            self._k1_inputs = inp
        return self._aux

    @property
    def events(self) -> int:
        return self.log.bits

    def encoder_events(self) -> List[EncoderEvent]:
        """Encoder position-change events since the last call (at most one per 8 ms)."""
        return self.encoder.take()

    def analog(self) -> AnalogReading:
        """The InterfaceKit's analog inputs now (noise drawn per call)."""
        a = self._current_aux()
        reading = self.analog_sensors.read(a['im'], a['i_s'], a['vb'])
        if self.wire_ratio is not None:      # the wire, not the sensor, sets the input: no noise
            reading = reading._replace(main_current_ratio=self.wire_ratio)
        return reading

    def truth(self) -> Truth:
        a, x = self._current_aux(), self.x
        ln, phi, th = x[L], x[PHI], x[TH]
        cp = math.cos(phi)
        pn, pe, pd = -ln * cp * math.sin(th), ln * math.sin(phi), -ln * cp * math.cos(th)
        lat = self.lat0 + math.degrees(pn / EARTH_R_M)
        lon = self.lon0 + math.degrees(pe / (EARTH_R_M * math.cos(math.radians(self.lat0))))
        tension = max(a['tension'], 0.0)
        p_gen = -(a['vm'] * a['im'] + a['vs'] * a['i_s'])
        return Truth(
            sim_time_s=self.t, cable_length_m=x[S], cable_speed_mps=x[SD], phi_rad=phi, theta_rad=th,
            tension_n=tension, glider_position_m=(pn, pe, pd), glider_attitude=(x[QW], x[QX], x[QY], x[QZ]),
            roll_rad=a['roll'], pitch_rad=a['pitch'], yaw_rad=a['yaw'], airspeed_mps=a['va'],
            alpha_rad=a['alpha'],
            pitch_setpoint_rad=self.pitch_sp if self.stall_pitch is None else self.stall_pitch, spoiler=self.spoiler,
            motor_speed_radps=self.winch.k * x[SD], main_current_a=a['im'], storage_current_a=a['i_s'],
            main_voltage_v=a['vm'], storage_voltage_v=a['vs'], battery_voltage_v=a['vb'], wind_mps=a['wind'],
            main_pulse_us=self.main_pulse, storage_pulse_us=self.storage_pulse,
            pulse_age_s=float('nan') if self.pulse_time is None else self.t - self.pulse_time,
            pulses_engaged=self.engaged, events=self.log.bits, active_faults=self.faults,
            roll_rate_radps=x[P], pitch_rate_radps=x[Q], yaw_rate_radps=x[R], lat_deg=lat, lon_deg=lon,
            alt_m=self.alt0 - pd, height_m=-pd, ground_velocity_mps=a['vel'], beta_rad=a['beta'],
            glider_distance_m=ln, elevation_rad=math.asin(max(-1.0, min(1.0, -pd / ln))) if ln > 0 else 0.0,
            lift_n=a['lift'], surfaces_rad=a['surf'], storage_motor_speed_radps=a['ws'],
            battery_current_a=(a['vm'] * a['im'] + a['vs'] * a['i_s']) / a['vb'],
            mech_power_w=tension * x[SD], elec_power_generated_w=p_gen, mech_energy_j=x[EMECH],
            elec_energy_generated_j=x[EELEC], aero_in_range=a['in_range'], on_ground=self.on_ground,
            launched=self.launched, tether_state=self.tether)
