"""The message contract's constants (kite_interfaces), once, for the plain-Python cores that must not import
rclpy or the generated messages: controller modes and phases, limit flags, the driver's fault flags, the
simulator's events and injectable faults, with their names. tests/common/test_contract.py holds every value
against the built kite_interfaces constants.
"""
from __future__ import annotations

from typing import Dict, List

# ControllerStatus.msg: modes and relay phases
MODE_STOP, MODE_LAUNCH, MODE_DEPLOY, MODE_RETRIEVE, MODE_AUTO, MODE_ADAPTIVE, MODE_FAULT = range(7)
MODE_NAMES = {MODE_STOP: 'STOP', MODE_LAUNCH: 'LAUNCH', MODE_DEPLOY: 'DEPLOY', MODE_RETRIEVE: 'RETRIEVE',
              MODE_AUTO: 'AUTO', MODE_ADAPTIVE: 'ADAPTIVE', MODE_FAULT: 'FAULT'}
PHASE_NONE, PHASE_REEL_OUT, PHASE_REEL_IN = 0, 1, 2

# ControllerStatus.msg: limit_flags
LIMIT_CABLE_MIN = 1
LIMIT_CABLE_MAX = 2
LIMIT_CURRENT_PEAK = 4
LIMIT_CURRENT_CONT = 8
LIMIT_TENSION_LOW = 16
LIMIT_VOLTAGE = 32
LIMIT_STALE_ESTIMATE = 64
LIMIT_LINK_LOST = 128
LIMIT_DRIVER_FAULT = 256
LIMIT_CABLE_BREAK = 512
LIMIT_STALL = 1024
LIMIT_TENSION_HIGH = 2048
LIMIT_AIRSPEED_LOW = 4096
LIMIT_ENVELOPE = 8192
LIMIT_OVERHEAD = 16384

# WinchSensors.msg: fault_flags (the driver's trips)
FAULT_NONE = 0
FAULT_COMMAND_STALE = 1
FAULT_ESTOP = 2
FAULT_MAIN_OVERCURRENT = 4
FAULT_STORAGE_OVERSPEED = 8
FAULT_UNDERVOLTAGE = 16
FAULT_ENCODER_STALE = 32
FAULT_SENSOR_RANGE = 64
FAULT_DEVICE_DETACHED = 128
FAULT_NOT_ARMED = 256

# SimTruth.msg: events
EVENT_SLACK = 1
EVENT_STALL = 2
EVENT_CRASH = 4
EVENT_RELEASED = 8
EVENT_ON_GROUND = 16

# SimFault.srv: injectable faults, by the names the plant takes
SIM_FAULTS = {'encoder_dropout': 1, 'stuck_main_current': 2, 'battery_sag': 4, 'link_loss': 8, 'gust': 16,
              'cable_break': 32, 'stall': 64, 'storage_overspeed': 128, 'drum_jam': 256, 'sensor_wire': 512,
              'analog_detach': 1024}
SIM_FAULT_LINK_LOSS = SIM_FAULTS['link_loss']


def _names(prefix: str, drop: str = '') -> Dict[int, str]:
    return {v: k[len(prefix):] for k, v in globals().items()
            if k.startswith(prefix) and isinstance(v, int) and k != drop}


LIMIT_NAMES = _names('LIMIT_')
FAULT_NAMES = _names('FAULT_', 'FAULT_NONE')
EVENT_NAMES = _names('EVENT_')


def flag_names(bits: int, names: Dict[int, str]) -> List[str]:
    """The names of the bits set in a flag word, lowest bit first."""
    return [n for b, n in sorted(names.items()) if bits & b]
