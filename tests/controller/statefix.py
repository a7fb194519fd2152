"""Builders for StateEstimate and GliderInfo in controller unit tests."""
from kite_control.control.glider import GliderInfo
from kite_control.control.settings import ControllerSettings
from kite_control.estimation.base import StateEstimate


def state(t=0.0, length=250.0, speed=0.0, current=0.0, tension=50.0, battery=24.0, valid=True,
          settings=ControllerSettings(), storage_current=-4.0):
    k = settings.winch_ratio_per_m
    return StateEstimate(t_s=t, estimator='test', cable_length_m=length, cable_speed_mps=speed, cable_accel_mps2=0.0,
                         motor_speed_radps=k * speed, tension_n=tension, main_current_a=current,
                         storage_current_a=storage_current, battery_voltage_v=battery, main_applied_voltage_v=0.0,
                         storage_applied_voltage_v=0.0, mech_power_w=tension * speed, elec_power_generated_w=0.0,
                         mech_energy_j=0.0, elec_energy_generated_j=0.0, valid=valid)


def glider(t=0.0, alt=80.0, link=True, airspeed=25.0):
    return GliderInfo(t_s=t, link_ok=link, relative_altitude_m=alt, airspeed_mps=airspeed)
