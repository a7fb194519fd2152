"""The drive laws the modes share: Figure 10.8's reel-out, the 10.3.3 reel-in current loop, the 10.3.2
storage current loop; their integrators reset on every mode or phase change (10.3.3)."""
from __future__ import annotations

from kite_control.control.deploy_law import StorageCurrentLoop, deploy_voltage
from kite_control.control.retrieve_law import RetrieveCurrentLoop
from kite_control.control.settings import CycleSettings, LimitSettings
from kite_control.estimation.base import StateEstimate
from kite_model.winch_settings import WinchSettings


class Drives:
    def __init__(self, winch: WinchSettings, cycle: CycleSettings, limits: LimitSettings):
        self.winch, self.cycle = winch, cycle
        self.storage_loop = StorageCurrentLoop(cycle.storage_kp_v_per_a, cycle.storage_ki_v_per_as,
                                               limits.storage_voltage_max_v)
        self.retrieve_loop = RetrieveCurrentLoop(cycle.retrieve_kp_v_per_a, cycle.retrieve_ki_v_per_as,
                                                 limits.main_voltage_max_v)

    def reset(self) -> None:
        self.storage_loop.reset()
        self.retrieve_loop.reset()

    def deploy(self, st: StateEstimate, current_mag_a: float, clamp_at_zero: bool = True) -> float:
        w = self.winch
        return deploy_voltage(st.motor_speed_radps, -current_mag_a, w.resistance_ohm, w.k_e_vs_per_rad,
                              clamp_at_zero)

    def retrieve(self, st: StateEstimate, dt: float, current_mag_a: float) -> float:
        w = self.winch
        return self.retrieve_loop.update(-current_mag_a, st.main_current_a, st.motor_speed_radps,
                                         w.resistance_ohm, w.k_e_vs_per_rad, dt)

    def storage(self, st: StateEstimate, dt: float) -> float:
        # the drum pulls the cable back (reel-in torque): negative in the pay-out convention
        return self.storage_loop.update(-self.cycle.storage_current_a, st.storage_current_a, dt)
