"""What every estimator takes and gives: the contract between driver data, estimator and controller."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol


@dataclass(frozen=True)
class SensorSample:
    """The content of one /winch/sensors message, SI, + pay-out (DESIGN.md section 3)."""
    t_s: float                        # receive time, s
    encoder_count: int                # raw counts, 4096 per motor rev
    encoder_event_time_s: float       # device time of the encoder event, s (irregular, may repeat)
    main_current_a: float
    storage_current_a: float
    battery_voltage_v: float
    main_applied_voltage_v: float
    storage_applied_voltage_v: float


@dataclass(frozen=True)
class StateEstimate:
    """The content of one /winch/state message (field names as kite_interfaces/WinchState)."""
    t_s: float
    estimator: str
    cable_length_m: float
    cable_speed_mps: float
    cable_accel_mps2: float
    motor_speed_radps: float
    tension_n: float
    main_current_a: float
    storage_current_a: float
    battery_voltage_v: float
    main_applied_voltage_v: float
    storage_applied_voltage_v: float
    mech_power_w: float
    elec_power_generated_w: float
    mech_energy_j: float
    elec_energy_generated_j: float
    valid: bool


class Estimator(Protocol):
    name: str

    def update(self, sample: SensorSample) -> StateEstimate:
        """Consume one sensor sample, return the estimate at its time (deterministic)."""
        ...

    def reset(self) -> None:
        ...
