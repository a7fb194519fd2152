"""The backend interface of the winch driver and its discovery by Python entry points (plain Python).

A backend talks to the hardware (or the simulator's hardware seam): configure opens the devices,
activate engages the two servo outputs at neutral, write sets the two pulse widths, go_safe drives
neutral at once, deactivate returns to neutral, close releases the devices. Sensor readings arrive
through a SensorSink, possibly on the backend's own threads (the Phidget library's).
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any, Dict, Mapping, Optional, Protocol, Sequence

from kite_common.params import ParamSpec

ENTRY_POINT_GROUP = 'kite_winch_driver.backends'


class BackendError(RuntimeError):
    """A backend could not do what was asked; str() says which device and why."""


class SensorSink(Protocol):
    """reading_time_s: when the reading was taken, on time.monotonic(), if the backend knows (None: now)."""

    def on_encoder(self, position: int, position_change: int, time_change_ms: float, event_time_s: float,
                   reading_time_s: Optional[float] = None) -> None:
        ...

    def on_analog(self, main_ratio: float, storage_ratio: float, battery_sensor_v: float,
                  reading_time_s: Optional[float] = None) -> None:
        ...

    def on_device(self, device: str, attached: bool, cause: str = '') -> None:
        ...


@dataclass
class SensorSnapshot:
    """The latest raw readings a backend has seen."""
    position: int = 0
    event_time_s: float = 0.0
    main_ratio: float = math.nan
    storage_ratio: float = math.nan
    battery_sensor_v: float = math.nan


class Backend(ABC):
    """One hardware boundary. PARAMS are declared on the driver node and passed to configure()."""
    name = ''
    PARAMS: Sequence[ParamSpec] = ()

    def __init__(self):
        self.snapshot = SensorSnapshot()

    @abstractmethod
    def configure(self, settings: Mapping[str, Any], sink: SensorSink, node: Optional[Any] = None) -> None:
        """Open the devices; raise BackendError naming the device on failure (nothing left open)."""

    @abstractmethod
    def activate(self) -> None:
        """Engage both outputs at neutral (1500 us)."""

    @abstractmethod
    def write(self, main_pulse_us: float, storage_pulse_us: float) -> None:
        """Set both pulse widths (one servo frame). Must not raise on a lost device: report it to the sink."""

    @abstractmethod
    def go_safe(self) -> None:
        """Both outputs neutral now, whatever state the backend is in; never raises."""

    def deactivate(self) -> None:
        self.go_safe()

    @abstractmethod
    def close(self) -> None:
        """Release the devices (outputs disengaged); never raises."""

    def poll(self) -> None:
        """Hand the sink the readings that have arrived but not been handed over yet, before a timeout is judged.
        Nothing to do where readings come on the device library's own threads (the Phidgets)."""
        return None

    def read(self) -> SensorSnapshot:
        return self.snapshot

    def report(self) -> Dict[str, str]:
        """What the devices say they are and the hardware failsafe's state (/diagnostics, kite preflight)."""
        return {}


def available() -> Dict[str, Any]:
    """Registered backends: name -> entry point."""
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def load_backend(name: str) -> type:
    """The Backend class registered under name, or BackendError listing the registered names."""
    eps = available()
    if name not in eps:
        raise BackendError(f"no winch driver backend named '{name}'; registered in entry point group "
                           f"'{ENTRY_POINT_GROUP}': {', '.join(sorted(eps)) or 'none'}")
    try:
        cls = eps[name].load()
    except Exception as exc:  # an import error in a backend must not take the driver down
        raise BackendError(f"backend '{name}' ({eps[name].value}) failed to load: {exc}") from exc
    if not (isinstance(cls, type) and issubclass(cls, Backend)):
        raise BackendError(f"entry point '{name}' ({eps[name].value}) is not a winch driver Backend")
    return cls
