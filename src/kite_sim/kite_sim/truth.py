"""The plant's true state as one record: field names as kite_interfaces/SimTruth, plus extras for the
autopilot emulation (rates, lat/lon/alt, ground velocity) and for tests and benchmarks.

A fresh record per call (slots, not frozen: it is built at up to 125 Hz and frozen dataclasses are slow
to build); treat it as read-only."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Tuple

from kite_sim.state import EELEC, EMECH, PHI, QW, QX, QY, QZ, SD, TH, L, P, Q, R, S

EARTH_R_M = 6371000.0


@dataclass(slots=True)
class Truth:
    # -- the SimTruth fields (SI, + pay-out; positions and vectors NED relative to the winch)
    sim_time_s: float
    cable_length_m: float             # paid out by the winch (= glider distance while taut)
    cable_speed_mps: float
    phi_rad: float
    theta_rad: float
    tension_n: float                  # >= 0 (clamped; slack is flagged)
    glider_position_m: Tuple[float, float, float]
    glider_attitude: Tuple[float, float, float, float]   # (w, x, y, z) body to NED
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    airspeed_mps: float
    alpha_rad: float
    pitch_setpoint_rad: float
    spoiler: float                    # 0 retracted - 1 full (thesis 5.3)
    motor_speed_radps: float
    main_current_a: float
    storage_current_a: float
    main_voltage_v: float
    storage_voltage_v: float
    battery_voltage_v: float
    wind_mps: Tuple[float, float, float]
    main_pulse_us: float              # nan: none received yet
    storage_pulse_us: float
    pulse_age_s: float                # nan: none received yet
    pulses_engaged: bool
    events: int
    active_faults: int
    # -- extras
    roll_rate_radps: float
    pitch_rate_radps: float
    yaw_rate_radps: float
    lat_deg: float
    lon_deg: float
    alt_m: float                      # above mean sea level (site altitude + height)
    height_m: float                   # above the winch
    ground_velocity_mps: Tuple[float, float, float]   # NED
    beta_rad: float
    glider_distance_m: float          # l, straight-line distance winch-glider
    elevation_rad: float              # tether elevation above the horizon
    lift_n: float
    surfaces_rad: Tuple[float, float, float]          # elevator, aileron, rudder
    storage_motor_speed_radps: float
    battery_current_a: float          # + discharging
    mech_power_w: float               # T * cable speed (+ generating)
    elec_power_generated_w: float     # into the battery from both drives (+ generating)
    mech_energy_j: float
    elec_energy_generated_j: float
    aero_in_range: bool               # inside the aero model's alpha/beta/airspeed validity
    on_ground: bool
    launched: bool
    tether_state: str                 # taut | slack | detached


def from_plant(plant, a) -> Truth:
    """The record at the plant's present state; a: its outputs there (dynamics.derivative's aux)."""
    x = plant.x
    ln, phi, th = x[L], x[PHI], x[TH]
    cp = math.cos(phi)
    pn, pe, pd = -ln * cp * math.sin(th), ln * math.sin(phi), -ln * cp * math.cos(th)
    lat = plant.lat0 + math.degrees(pn / EARTH_R_M)
    lon = plant.lon0 + math.degrees(pe / (EARTH_R_M * math.cos(math.radians(plant.lat0))))
    tension = max(a['tension'], 0.0)
    p_gen = -(a['vm'] * a['im'] + a['vs'] * a['i_s'])
    stall_pitch = plant.injected.stall_pitch
    return Truth(
        sim_time_s=plant.t, cable_length_m=x[S], cable_speed_mps=x[SD], phi_rad=phi, theta_rad=th,
        tension_n=tension, glider_position_m=(pn, pe, pd), glider_attitude=(x[QW], x[QX], x[QY], x[QZ]),
        roll_rad=a['roll'], pitch_rad=a['pitch'], yaw_rad=a['yaw'], airspeed_mps=a['va'],
        alpha_rad=a['alpha'],
        pitch_setpoint_rad=plant.pitch_sp if stall_pitch is None else stall_pitch, spoiler=plant.spoiler,
        motor_speed_radps=plant.winch.k * x[SD], main_current_a=a['im'], storage_current_a=a['i_s'],
        main_voltage_v=a['vm'], storage_voltage_v=a['vs'], battery_voltage_v=a['vb'], wind_mps=a['wind'],
        main_pulse_us=plant.main_pulse, storage_pulse_us=plant.storage_pulse,
        pulse_age_s=float('nan') if plant.pulse_time is None else plant.t - plant.pulse_time,
        pulses_engaged=plant.engaged, events=plant.log.bits, active_faults=plant.faults,
        roll_rate_radps=x[P], pitch_rate_radps=x[Q], yaw_rate_radps=x[R], lat_deg=lat, lon_deg=lon,
        alt_m=plant.alt0 - pd, height_m=-pd, ground_velocity_mps=a['vel'], beta_rad=a['beta'],
        glider_distance_m=ln, elevation_rad=math.asin(max(-1.0, min(1.0, -pd / ln))) if ln > 0 else 0.0,
        lift_n=a['lift'], surfaces_rad=a['surf'], storage_motor_speed_radps=a['ws'],
        battery_current_a=(a['vm'] * a['im'] + a['vs'] * a['i_s']) / a['vb'],
        mech_power_w=tension * x[SD], elec_power_generated_w=p_gen, mech_energy_j=x[EMECH],
        elec_energy_generated_j=x[EELEC], aero_in_range=a['in_range'], on_ground=plant.on_ground,
        launched=plant.launched, tether_state=plant.tether)
