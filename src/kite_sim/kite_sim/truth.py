"""The plant's true state as one record: field names as kite_interfaces/SimTruth, plus extras for the
autopilot emulation (rates, lat/lon/alt, ground velocity) and for tests and benchmarks.

A fresh record per call (slots, not frozen: it is built at up to 125 Hz and frozen dataclasses are slow
to build); treat it as read-only."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Tuple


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
