"""The safety layer in the loop of a nominal run: kite_sim plant, kite_control phase machine and estimator.

No trip may fire in the scenarios' normal operation (a launch at the sensor's rail, Table 6.4
deploy currents), or the driver would make the system unusable; the limits must still be close
enough to bite (the figures checked below).
"""
import math

import pytest

from kite_control.control import phases as P
from kite_control.control.phases import GliderInfo
from kite_control.estimation.base import SensorSample
from kite_sim.plant import Plant
from kite_sim.scenario import load_scenario
from kite_tools.batch import MODES, TELEMETRY_PERIOD_S, _estimator, controller_settings
from kite_winch_driver.safety import Safety, fault_names


def run_through_safety(name, duration_s):
    sc = load_scenario(name, [])
    settings = controller_settings(sc)
    _, est = _estimator(sc)
    plant, pm, safety = Plant(sc), P.PhaseMachine(settings), Safety()
    safety.activate(plant.t)
    dt = 1.0 / settings.control_rate_hz
    out, state, glider, next_tel, requested, seq = safety.frame(plant.t), None, None, plant.t, False, 0
    trips, peak_a, heat_max, modes = [], 0.0, 0.0, set()
    while plant.t < duration_s:
        plant.step(dt)
        t, truth = plant.t, plant.truth()
        for e in plant.encoder_events():
            safety.on_encoder(t, e.position, e.event_time_s)
        a = plant.analog()
        safety.on_analog(t, a.main_current_ratio, a.storage_current_ratio, a.battery_sensor_v)
        r = safety.readings
        state = est.update(SensorSample(
            t_s=t, encoder_count=r.encoder_position, encoder_event_time_s=r.encoder_event_time_s,
            main_current_a=r.main_current_a, storage_current_a=r.storage_current_a, battery_voltage_v=r.battery_v,
            main_applied_voltage_v=out.main_applied_v, storage_applied_voltage_v=out.storage_applied_v))
        if t >= next_tel - 1e-9:
            glider = GliderInfo(t_s=t, link_ok=True, relative_altitude_m=truth.height_m,
                                airspeed_mps=truth.airspeed_mps, pitch_rad=truth.pitch_rad)
            next_tel += TELEMETRY_PERIOD_S
        if not requested and state is not None and state.valid:
            mode = MODES[str(sc.controller.get('mode', 'auto'))]
            ok, reason = pm.request_mode(mode, P.Context(t, state, glider, 0))
            if not ok and 'on the ground' in reason:
                ok, reason = pm.request_mode(P.MODE_LAUNCH, P.Context(t, state, glider, 0), after_launch=mode)
            requested = ok
        pm.on_raw_reading(t, r.main_current_a, out.main_applied_v)   # the fast current guard, as the node calls it
        d = pm.update(t, state, glider, safety.faults & ~256)
        seq += 1
        safety.on_command(t, d.main_voltage_v, d.storage_voltage_v, True, seq)
        out = safety.frame(t)
        trips += [(round(t, 2), fault_names(bit), cause) for bit, cause in safety.take_new_faults()]
        plant.set_pulses(out.main_pulse_us, out.storage_pulse_us)
        if requested:
            plant.set_pitch_setpoint(d.pitch_setpoint_rad)
        peak_a, heat_max = max(peak_a, abs(r.main_current_a)), max(heat_max, r.heat_a2)
        modes.add(pm.mode)
    return trips, peak_a, math.sqrt(heat_max), modes, pm.status()['cycle_count']


@pytest.mark.parametrize('scenario,duration_s,min_cycles', [('baseline', 40.0, 0), ('thesis-6.4c', 150.0, 1)])
def test_nominal_run_does_not_trip(scenario, duration_s, min_cycles):
    trips, peak_a, rms_max, modes, cycles = run_through_safety(scenario, duration_s)
    print(f'{scenario}: peak {peak_a:.1f} A, RMS (heating) max {rms_max:.1f} A, cycles {cycles}, modes {modes}')
    assert trips == []
    assert P.MODE_FAULT not in modes
    assert cycles >= min_cycles                         # the run did what it is for (baseline: the launch)
    assert peak_a > 25.0                                # the peak limit was approached, not idle
