"""The sim node's emulated MP2028 (kite_sim.mavlink_emulator): its pymavlink connection, its settings
from the node's parameters and their live changes, and its figures for /diagnostics."""
import time

from pymavlink import mavutil

from kite_sim.mavlink_emulator import EmulatorSettings, MavlinkEmulator

SETTINGS_PARAMS = ('telemetry_rate_hz', 'home_lat_deg', 'home_lon_deg', 'home_alt_m', 'release_servo',
                   'spoiler_actuator')   # node parameters named as the EmulatorSettings fields


def open_emulator(params) -> MavlinkEmulator:
    """The emulator on params['mavlink_url'], with no plant yet (set_plant gives it one)."""
    link = mavutil.mavlink_connection(params['mavlink_url'], source_system=1, source_component=1)
    return MavlinkEmulator(None, link, time.monotonic, EmulatorSettings(**{k: params[k] for k in SETTINGS_PARAMS}))


def apply_params(emulator: MavlinkEmulator, changed) -> None:
    """The parameters that take effect at once (the home position waits for /sim/reset)."""
    if 'telemetry_rate_hz' in changed:
        emulator.set_telemetry_rate(changed['telemetry_rate_hz'])
    if 'release_servo' in changed:
        emulator.settings.release_servo = changed['release_servo']
    if 'spoiler_actuator' in changed:
        emulator.settings.spoiler_actuator = changed['spoiler_actuator']


def diagnostic_values(emulator: MavlinkEmulator) -> dict:
    c = emulator.counters
    return {'mavlink_sent': sum(c.sent.values()), 'mavlink_received': sum(c.received.values()),
            'mavlink_bad_data': c.bad_data, 'mavlink_link_lost': emulator.link_lost,
            'cable_released': emulator.released, 'mavlink_refused_setpoints': c.refused_setpoints,
            'mavlink_not_for_us': c.not_for_us, 'mavlink_transport_errors': c.transport_errors,
            'pitch_setpoint_rad': 'none' if emulator.last_setpoint_rad is None
            else round(emulator.last_setpoint_rad, 4)}
