"""Injected faults (kite_interfaces/SimFault names and bits; what each does: docs/sim.md "Faults").

`InjectedFaults` is owned by the Plant: it keeps the active bits, the expiry times, and the values the
derivative reads (battery sag, stall pitch, slipping storage motor speed, jammed drum, broken wire's
ratio); the effects that live elsewhere (encoder, analog sensors, wind, tether) it applies to the plant.
"""
from __future__ import annotations

import math
from typing import Dict, Optional, Tuple

from kite_model.contract import SIM_FAULTS
from kite_sim.dc_motor import free_speed_radps
from kite_sim.state import LD, SD
from kite_sim.tether import TAUT
from kite_sim.wind import Gust

FAULTS = SIM_FAULTS
DEFAULT_SAG_V = 5.0                 # battery_sag with value 0: ~20 % of 25 V
DEFAULT_STALL_PITCH_RAD = 0.7       # stall fault with value 0: pitch up 40 deg
OVERSPEED_FACTOR = 1.3              # storage_overspeed with value 0: 1.3 x its 12 V free speed
BROKEN_WIRE_RATIO = 0.0             # sensor_wire with value 0: a broken wire reads the pull-down's ~0 V (assumed)


def checked(name: str, active: bool, value, duration_s) -> Tuple[float, float]:
    """(value, duration_s) as floats; ValueError naming what is wrong with the request."""
    if name not in FAULTS:
        raise ValueError(f'unknown fault {name!r}; known: {", ".join(FAULTS)}')
    value, duration_s = float(value), float(duration_s)
    if not (math.isfinite(value) and math.isfinite(duration_s)) or duration_s < 0:
        raise ValueError(f'fault {name}: value {value!r} and duration_s {duration_s!r} must be finite, '
                         'duration_s >= 0')
    if name == 'sensor_wire' and active and not 0.0 <= value <= 1.0:
        raise ValueError(f'fault sensor_wire: value {value!r} is not a voltage ratio the InterfaceKit can '
                         'report, [0, 1] (0: a broken wire, 1: shorted to +5 V)')
    return value, duration_s


class InjectedFaults:
    def __init__(self, plant):
        self._plant = plant
        self.bits = 0
        self.until: Dict[str, float] = {}          # fault name -> plant time it clears itself
        self.sag_v = 0.0
        self.stall_pitch: Optional[float] = None
        self.storage_slip: Optional[float] = None  # overspeed: storage motor speed while slipping
        self.drum_jammed = False                   # the capstan cannot turn (independent of lock_winch)
        self.wire_ratio: Optional[float] = None    # sensor_wire: what the main 1122's input reads

    def inject(self, name: str, active: bool, value: float = 0.0, duration_s: float = 0.0) -> int:
        """Inject or clear a fault; returns the active fault bits."""
        value, duration_s = checked(name, active, value, duration_s)
        bit, t = FAULTS[name], self._plant.t
        if active:
            self.bits |= bit
            if duration_s > 0 and name != 'gust':
                self.until[name] = t + duration_s
        else:
            self.bits &= ~bit
            self.until.pop(name, None)
        self._apply(name, active, value, duration_s)
        return self.bits

    def _apply(self, name: str, active: bool, value: float, duration_s: float) -> None:
        plant = self._plant
        if name == 'encoder_dropout':
            plant.encoder.dropout = active
        elif name == 'stuck_main_current':
            plant.analog_sensors.stick_main(active)
        elif name == 'battery_sag':
            self.sag_v = (value or DEFAULT_SAG_V) if active else 0.0
        elif name == 'gust':
            self._gust(active, value, duration_s)
        elif name == 'cable_break' and active:
            plant.release_cable()
        elif name == 'stall':
            self.stall_pitch = (value or DEFAULT_STALL_PITCH_RAD) if active else None
        elif name == 'storage_overspeed':
            storage = plant.winch.params.storage
            free = free_speed_radps(storage, storage.v_max_v)
            self.storage_slip = -(value or OVERSPEED_FACTOR * free) if active else None
        elif name == 'drum_jam':
            self._jam(active)
        elif name == 'sensor_wire':
            self.wire_ratio = (value or BROKEN_WIRE_RATIO) if active else None

    def _gust(self, active: bool, value: float, duration_s: float) -> None:
        """A 1 - cos gust over duration_s, or a step held until cleared if 0 (kept by the wind, not here)."""
        plant = self._plant
        if active:
            plant.wind.add_gust(Gust(plant.t, duration_s, value, hold=duration_s == 0))
            if duration_s > 0:
                self.until['gust'] = plant.t + duration_s
        else:
            plant.wind.remove_held()

    def _jam(self, jammed: bool) -> None:
        """The capstan seizes: the drum stops at once (its speed, and the glider's along a taut tether, to 0)
        and stays still; the main motor then has no back emf and draws V/R (eq 3.27 with w = 0)."""
        self.drum_jammed = bool(jammed)
        if jammed:
            x = self._plant.x
            x[SD] = 0.0
            if self._plant.tether == TAUT:
                x[LD] = 0.0

    def expire(self) -> None:
        """Clear the faults whose duration is over (through the plant, so its cached outputs go too)."""
        t = self._plant.t
        for name, until in list(self.until.items()):
            if t >= until - 1e-12:
                self._plant.inject_fault(name, False)
