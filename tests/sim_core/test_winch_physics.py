"""Winch physics against the thesis's numbers: eq 8.3, eq 10.1, and the winch energy balance."""
import random

import pytest

from kite_model.winch import MAIN_MOTOR, THESIS_WINCH, MotorParams
from kite_sim import dc_motor
from kite_sim.battery import BatteryParams, terminal_voltage
from kite_sim.plant import Plant
from kite_sim.scenario import load_scenario
from kite_sim.winch import WinchModel, tension_from_torque


def test_eq_8_3_free_running_speed_at_24v_minus_12a():
    # eq 8.3: w = (V - i R) / K_e with R 0.177, K_e 0.0491 -> ~532 rad/s
    m = MotorParams(**{**MAIN_MOTOR.__dict__, 'resistance_ohm': 0.177, 'k_e_vs_per_rad': 0.0491})
    assert dc_motor.steady_speed(m, 24.0, -12.0) == pytest.approx(532.0, abs=0.5)


def test_integrated_winch_settles_on_eq_8_3():
    """A winch at 24 V pulled out by a constant tension settles where eq 8.3 holds (integrated, not assumed)."""
    wm = WinchModel.from_params(THESIS_WINCH, storage=False)
    m = THESIS_WINCH.main
    # what holds -12 A at ~532 rad/s: the current's force plus the friction at that speed (estimate only)
    tension = 12.0 * wm.force_per_a + wm.params.main.friction_nms_per_rad * wm.k * 532.0
    sd, h = 0.0, 1e-3
    for _ in range(20000):  # 20 s, far beyond the mechanical time constant (~2 s)
        def acc(v):
            i = dc_motor.quasi_static_current(m, 24.0, wm.k * v)
            return (wm.cable_force(i, 0.0, v, storage_coupled=False) + tension) / wm.mass_kg
        k1 = acc(sd)
        k2 = acc(sd + 0.5 * h * k1)
        k3 = acc(sd + 0.5 * h * k2)
        k4 = acc(sd + h * k3)
        sd += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    w = wm.k * sd
    i = dc_motor.quasi_static_current(m, 24.0, w)
    assert -12.2 < i < -11.8          # generating, at the eq 8.3 operating point
    assert w == pytest.approx(dc_motor.steady_speed(m, 24.0, i), rel=1e-6)
    assert w == pytest.approx(532.0, rel=0.01)


def test_eq_10_1_tension_at_1nm_gear_60_18_radius_22mm():
    assert tension_from_torque(1.0, 60.0 / 18.0, 0.022) == pytest.approx(151.5, abs=0.1)


def test_battery_sags_about_20_percent_at_launch_current():
    b = BatteryParams()
    sag = 1.0 - terminal_voltage(b, 35.0) / b.ocv_v   # ~35 A launch draw (Figure 10.32: ~20 %)
    assert 0.17 < sag < 0.23


def _energy_run(overrides, duration_s, seed):
    sc = load_scenario('baseline', ['sim.start=airborne', 'glider.pitch_setpoint_deg=10'] + overrides)
    plant = Plant(sc)
    rng = random.Random(seed)
    e0 = plant.energies()
    while plant.t < duration_s - 1e-9:
        plant.set_pulses(rng.uniform(1150, 1850), rng.uniform(1350, 1650))   # random voltage profile
        plant.step(0.25)
    e1 = plant.energies()
    elec_in = -(e1['elec_generated_j'] - e0['elec_generated_j'])
    mech_in = e1['mech_in_j'] - e0['mech_in_j']        # work of the tension on the winch
    losses = (e1['copper_loss_j'] - e0['copper_loss_j']) + (e1['friction_loss_j'] - e0['friction_loss_j'])
    stored = e1['winch_stored_j'] - e0['winch_stored_j']
    return elec_in, mech_in, losses, stored, plant


@pytest.mark.parametrize('model,overrides,duration', [
    ('quasi_static', [], 60.0),
    ('full', ['sim.motor_model=full', 'sim.step_s=0.00025'], 2.0),
])
def test_winch_energy_balance_random_voltage_profile(model, overrides, duration):
    """electrical in + tension work in = copper + friction losses + change in stored energy, within 0.5 %."""
    elec_in, mech_in, losses, stored, plant = _energy_run(overrides, duration, seed=3)
    imbalance = elec_in + mech_in - losses - stored
    scale = max(abs(elec_in), losses)
    assert scale > 50.0, f'profile moved too little energy to test ({scale:.1f} J)'
    assert abs(imbalance) / scale < 0.005, (model, elec_in, mech_in, losses, stored)
