"""The plant: winch, battery, Sabertooth, tether, glider, autopilot, wind and the Phidget sensors, composed
and integrated with fixed-step RK4 (plain Python, no rclpy).

Where things are: the state vector's layout in state.py; dx/dt in dynamics.py (calling the equation
modules); the event transitions, checked at every sub-step's start on the exact state, in events.py;
injected faults in faults.py; the output record in truth.py. Inputs (pulses, set-points, faults) are
held over a sub-step.
"""
from __future__ import annotations

import math
from typing import List, Optional

from kite_sim import events as ev
from kite_sim import truth as truth_record
from kite_sim.dc_motor import FULL
from kite_sim.drives import Drives
from kite_sim.dynamics import derivative
from kite_sim.faults import BROKEN_WIRE_RATIO, FAULTS, InjectedFaults
from kite_sim.glider import euler_from_quaternion, inertia_terms, normalized, quaternion_from_euler
from kite_sim.sabertooth import Channel, check_pulse
from kite_sim.scenario import Scenario
from kite_sim.sensors import AnalogReading, AnalogSensors, Encoder, EncoderEvent
from kite_sim.state import ECU, EELEC, EFR, EMECH, IM, IS, LD, QW, QX, QY, QZ, SD, L, Q, S, at_rest
from kite_sim.tether import DETACHED, TAUT
from kite_sim.truth import Truth
from kite_sim.winch import WinchModel
from kite_sim.wind import Wind

__all__ = ['Plant', 'FAULTS', 'BROKEN_WIRE_RATIO']   # the fault names and a default, re-exported for tests


class Plant:
    """The simulated world behind the hardware seam; the API is in docs/sim.md ("API")."""

    def __init__(self, scenario: Scenario, aero: bool = True):
        self.scenario = sc = scenario
        raw = sc.raw
        self.glider = sc.glider_params()
        self.inertia = inertia_terms(self.glider)
        self.winch = WinchModel.from_params(sc.winch_params(), storage=bool(raw['winch']['storage_drum']))
        self.battery = sc.battery_params()
        sab = sc.sabertooth_params()
        self.main_ch, self.storage_ch = Channel(sab), Channel(sab)
        self.wind = Wind(sc.wind_params())
        self.gains = sc.autopilot_gains()
        self.encoder = Encoder()
        self.analog_sensors = AnalogSensors(sc.analog_params())
        self.aero_on = aero
        self.step_s = float(raw['sim']['step_s'])
        self.full_electrical = raw['sim']['motor_model'] == FULL
        self.drives = Drives(self.winch, self.battery, self.full_electrical)
        self.cable_kpm = float(raw['tether']['cable_kg_per_m'])
        self.cable_cd = float(raw['tether']['drag_coefficient'])
        self.cable_d = float(raw['tether']['diameter_m'])
        g = raw['glider']
        self.flap_rad, self.spoiler = float(g['flap_rad']), float(g['spoiler'])
        self.pitch_sp = math.radians(float(g['pitch_setpoint_deg']))
        self.yaw_sp = 0.0                          # into the wind: the wind blows towards South
        self.ground_pitch_max = math.radians(float(g['ground_pitch_max_deg']))
        site = raw['site']
        self.lat0, self.lon0, self.alt0 = float(site['lat_deg']), float(site['lon_deg']), float(site['alt_m'])
        self.log = ev.EventLog()
        self.injected = InjectedFaults(self)
        self.main_pulse = self.storage_pulse = float('nan')
        self.pulse_time: Optional[float] = None
        self.engaged = False
        self.t = 0.0
        self.winch_locked = False
        self._aux = None                           # outputs at the present state, once evaluated
        self._k1, self._k1_inputs = None, None     # the derivative that evaluation gave, and its inputs
        self._ground_start(float(g['ground_length_m']))
        if raw['sim']['start'] == 'airborne':
            self.launch_airborne()
            self.log = ev.EventLog()   # it never was on the ground

    # ---------------------------------------------------------------- set-up
    def _ground_start(self, length_m: float) -> None:
        self.x = at_rest(length_m, math.pi / 2.0, 0.0, self.yaw_sp)
        self.on_ground, self.launched, self.crashed = True, False, False
        self.tether = TAUT
        self.log.set(self.t, ev.EVENT_ON_GROUND, True)
        self.encoder.reset_to(self.winch.k * self.x[S], self.t)
        self._aux = None

    def launch_airborne(self) -> None:
        """Put the glider in the air on a taut tether (for demos): scenario glider.airborne_*; at rest in
        the ground frame, at the pitch set-point, heading into the wind."""
        g = self.scenario.raw['glider']
        x = at_rest(float(g['airborne_length_m']), math.radians(float(g['airborne_theta_deg'])), self.pitch_sp,
                    self.yaw_sp)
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

    @property
    def drum_jammed(self) -> bool:
        """drum_jam fault: the capstan cannot turn (independent of lock_winch)."""
        return self.injected.drum_jammed

    def release_cable(self) -> bool:
        """Release the cable at the glider; False if it was already detached."""
        was = self.tether != DETACHED
        self.tether, self._aux = DETACHED, None
        self.log.set(self.t, ev.EVENT_RELEASED, True)
        self.log.set(self.t, ev.EVENT_SLACK, False)
        return was

    def inject_fault(self, name: str, active: bool, value: float = 0.0, duration_s: float = 0.0) -> int:
        """Inject or clear a fault (SimFault.srv names, faults.py); returns the active fault bits."""
        bits = self.injected.inject(name, active, value, duration_s)
        self._aux = None
        return bits

    @property
    def faults(self) -> int:
        """The active fault bits (SimFault FAULT_*)."""
        return self.injected.bits

    @property
    def analog_attached(self) -> bool:
        """False while the analog_detach fault holds: the InterfaceKit is off the USB (no readings reach the
        driver; the plant still computes them)."""
        return not self.injected.bits & FAULTS['analog_detach']

    def energies(self) -> dict:
        """Integrated energies, J: mechanical work of the tension on the winch (+ generating), electrical
        energy generated by both drives, copper and friction losses, and the winch's stored energy now."""
        x = self.x
        stored = self.winch.stored_energy_j(x[SD], x[IM], x[IS], with_inductance=self.full_electrical)
        return {'mech_in_j': x[EMECH], 'elec_generated_j': x[EELEC], 'copper_loss_j': x[ECU],
                'friction_loss_j': x[EFR], 'winch_stored_j': stored}

    # ---------------------------------------------------------------- stepping
    _deriv = derivative   # dx/dt (self, t, x, duties, current limits, want_aux): dynamics.py

    def _inputs(self):
        return (self.main_ch.duty(self.t), self.storage_ch.duty(self.t),
                self.main_ch.current_limit_a(), self.storage_ch.current_limit_a())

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
        if self.injected.until:
            self.injected.expire()
        t, f = self.t, self._deriv
        inp = self._inputs()
        if self._aux is not None and self._k1_inputs == inp:
            k1, aux = self._k1, self._aux      # truth() already evaluated this state with these inputs
        else:
            k1, aux = f(t, self.x, *inp, True)
        if ev.update(self, aux):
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
        self._after_substep(t, h, x, xn, aux)

    def _after_substep(self, t: float, h: float, x: List[float], xn: List[float], aux) -> None:
        """Constraints on the new state (unit quaternion, ground, taut tether, drum end), then the sensors."""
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
        self.encoder.sample_step(t, x[S], t + h, xn[S], self.winch.k, x[SD], xn[SD])
        self.x, self.t, self._aux = xn, t + h, None

    def _clamp_ground_pitch(self, x: List[float]) -> None:
        _, pitch, yaw = euler_from_quaternion(x[QW], x[QX], x[QY], x[QZ])
        lo, hi = 0.0, self.ground_pitch_max
        if pitch < lo or pitch > hi:
            x[QW], x[QX], x[QY], x[QZ] = quaternion_from_euler(0.0, min(max(pitch, lo), hi), yaw)
            x[Q] = 0.0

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

    @property
    def wire_ratio(self) -> Optional[float]:
        """sensor_wire fault: what the main 1122's input reads (None: the sensor's own reading)."""
        return self.injected.wire_ratio

    def analog(self) -> AnalogReading:
        """The InterfaceKit's analog inputs now (noise drawn per call)."""
        a = self._current_aux()
        reading = self.analog_sensors.read(a['im'], a['i_s'], a['vb'])
        wire = self.injected.wire_ratio
        if wire is not None:      # the wire, not the sensor, sets the input: no noise
            reading = reading._replace(main_current_ratio=wire)
        return reading

    def truth(self) -> Truth:
        return truth_record.from_plant(self, self._current_aux())
