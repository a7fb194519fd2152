"""The fake RCServo (AdvancedServo 1061 channels), its failsafe as fake_phidget22's docstring says."""
from __future__ import annotations

import threading
from typing import List, Optional

from fake_phidget22 import ErrorCode, ErrorEventCode, Phidget, PhidgetException, world


class RCServo(Phidget):
    _CLASS = 'RCServo'
    _PULSE_MIN, _PULSE_MAX = 0.083, 2730.666      # AdvancedServo 1061 pulse width range, us

    def __init__(self):
        super().__init__()
        self._minPulse, self._maxPulse = 544.0, 2400.0
        self._minPos, self._maxPos = 0.0, 180.0
        self._target = None
        self._engaged = False
        self._ramping = True
        self._failsafe_ms: Optional[int] = None
        self._failsafe_deadline = 0.0
        self._failsafe_state = False
        self._hang: Optional[threading.Event] = None
        self.history: List[tuple] = []          # (target position, engaged) as written, for the tests
        self.events: List[tuple] = []           # (world.clock(), what, value): target, engaged, failsafe, reset

    # ---- failsafe ---------------------------------------------------------------------------------
    def _event(self, what, value=None):
        self.events.append((world.clock(), what, value))
        if world.remote is not None:
            world.remote.send(self, what, value)

    def _need_usable(self):
        self._need_attached()
        if self._failsafe_state:
            raise PhidgetException(ErrorCode.EPHIDGET_FAILSAFE)

    def _reload(self):
        """Any of the setters the library lists reloads the failsafe timer."""
        if self._failsafe_ms is not None:
            self._failsafe_deadline = world.clock() + self._failsafe_ms / 1000.0

    def getMinFailsafeTime(self):
        self._need_attached()
        if world.failsafe_unsupported:
            raise PhidgetException(ErrorCode.EPHIDGET_UNSUPPORTED)
        return world.min_failsafe_ms

    def getMaxFailsafeTime(self):
        self._need_attached()
        if world.failsafe_unsupported:
            raise PhidgetException(ErrorCode.EPHIDGET_UNSUPPORTED)
        return world.max_failsafe_ms

    def enableFailsafe(self, failsafeTime):
        self._need_usable()
        if world.failsafe_unsupported:
            raise PhidgetException(ErrorCode.EPHIDGET_UNSUPPORTED)
        self._need_range(failsafeTime, world.min_failsafe_ms, world.max_failsafe_ms)
        self._failsafe_ms = int(failsafeTime)
        self._reload()
        self._event('enable_failsafe', self._failsafe_ms)
        world.start_failsafe_clock()

    def resetFailsafe(self):
        self._need_usable()
        if self._failsafe_ms is None:
            raise PhidgetException(ErrorCode.EPHIDGET_NOTCONFIGURED, 'no failsafe timer has been set')
        self._reload()
        self._event('reset')

    def _check_failsafe(self, now):
        if self._failsafe_ms is None or self._failsafe_state or not self._attached or now < self._failsafe_deadline:
            return
        self._failsafe_state = True
        self._engaged = False
        self.events.append((now, 'failsafe', self._failsafe_ms))
        if self._Error:
            self._Error(self, ErrorEventCode.EEPHIDGET_FAILSAFE, 'Failsafe procedure initiated.')

    def _on_detach(self):
        self._engaged = False
        self._failsafe_ms, self._failsafe_state = None, False     # a re-plugged board starts without one

    def _on_close(self):
        self._failsafe_ms, self._failsafe_state = None, False     # closing is the one way out of the state
        if world.remote is not None:
            world.remote.send(self, 'close', None)

    def hang_next_target(self, release: threading.Event) -> None:
        """Test hook: the next setTargetPosition blocks (in whatever thread calls it) until release is set."""
        self._hang = release

    # ---- the RCServo API the backend uses -----------------------------------------------------------
    def setMinPulseWidth(self, value):
        self._need_usable()
        self._need_range(value, self._PULSE_MIN, self._maxPulse)
        self._minPulse = value
        self._reload()

    def setMaxPulseWidth(self, value):
        self._need_usable()
        self._need_range(value, self._minPulse, self._PULSE_MAX)
        self._maxPulse = value
        self._reload()

    def setMinPosition(self, value):
        self._need_usable()
        self._need_range(value, -1e300, self._maxPos)
        self._minPos = value
        self._reload()

    def setMaxPosition(self, value):
        self._need_usable()
        self._need_range(value, self._minPos, 1e300)
        self._maxPos = value
        self._reload()

    def setSpeedRampingState(self, state):
        self._need_usable()
        self._ramping = bool(state)
        self._reload()

    def getSpeedRampingState(self):
        self._need_attached()
        return self._ramping

    def setTargetPosition(self, position):
        hang, self._hang = self._hang, None
        if hang is not None:
            self.events.append((world.clock(), 'hung', position))
            hang.wait()
        self._need_usable()
        self._need_range(position, self._minPos, self._maxPos)
        self._target = position
        self.history.append((position, self._engaged))
        self._event('target', self.pulse_us())

    def getTargetPosition(self):
        self._need_attached()
        if self._target is None:
            raise PhidgetException(ErrorCode.EPHIDGET_UNKNOWNVAL)
        return self._target

    def setEngaged(self, engaged):
        self._need_usable()
        self._engaged = bool(engaged)
        self._reload()
        self._event('engaged', self._engaged)

    def getEngaged(self):
        self._need_attached()
        return self._engaged

    def pulse_us(self) -> Optional[float]:
        """Test hook: the pulse width on the wire (None when not engaged)."""
        if not (self._attached and self._engaged and self._target is not None):
            return None
        frac = (self._target - self._minPos) / (self._maxPos - self._minPos)
        return self._minPulse + frac * (self._maxPulse - self._minPulse)
