"""Cable release: MAV_CMD_DO_SET_SERVO, then wait for its COMMAND_ACK, with retries (plain Python).

The caller's thread blocks in ReleaseProcedure.run (the node runs it in its own callback group); the
reader thread hands acks over through AckBoard.
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Callable, Dict, Optional, Tuple

from kite_control.mavlink import mavlink

NO_ACK = 255


def result_name(result: int) -> str:
    entry = mavlink.enums['MAV_RESULT'].get(result)
    return entry.name if entry else ('no ack' if result == NO_ACK else f'MAV_RESULT {result}')


class AckBoard:
    """COMMAND_ACKs by command id, for threads that wait on them."""

    def __init__(self):
        self._cv = threading.Condition()
        self._acks: Dict[int, Tuple[int, int]] = {}  # command -> (result, serial)
        self._serial = 0

    def deliver(self, command: int, result: int, now_s: float) -> None:
        with self._cv:
            self._serial += 1
            self._acks[command] = (result, self._serial)
            self._cv.notify_all()

    def mark(self) -> int:
        with self._cv:
            return self._serial

    def wait(self, command: int, after: int, timeout_s: float) -> Optional[Tuple[int, int]]:
        """(result, mark) of the latest ack for command delivered after mark `after`, or None on timeout."""
        deadline = time.monotonic() + timeout_s
        with self._cv:
            while True:
                got = self._acks.get(command)
                if got is not None and got[1] > after:
                    return got
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._cv.wait(left)


@dataclass
class ReleaseResult:
    success: bool
    mav_result: int
    attempts: int
    message: str


def set_servo_command(servo: int, pulse_us: int, target_system: int, target_component: int,
                      confirmation: int):
    # DO_SET_SERVO: param1 servo instance, param2 PWM in us; confirmation counts the retransmissions
    return mavlink.MAVLink_command_long_message(target_system, target_component, mavlink.MAV_CMD_DO_SET_SERVO,
                                                confirmation, float(servo), float(pulse_us), 0, 0, 0, 0, 0)


class ReleaseProcedure:
    def __init__(self, send: Callable[[object], None], acks: AckBoard, target_system: int = 1,
                 target_component: int = 1):
        self._send = send
        self._acks = acks
        self.target_system, self.target_component = target_system, target_component
        self._busy = threading.Lock()

    def run(self, servo: int, pulse_us: int, timeout_s: float, retries: int) -> ReleaseResult:
        """Send up to 1 + retries commands, each waiting timeout_s for the ack."""
        if not 1 <= servo <= 255 or not 500 <= pulse_us <= 2500:
            return ReleaseResult(False, NO_ACK, 0, f'refused: servo {servo} must be 1..255 and pulse '
                                 f'{pulse_us} us within 500..2500 us')
        if not self._busy.acquire(blocking=False):
            return ReleaseResult(False, NO_ACK, 0, 'refused: a release is already in progress')
        try:
            start = time.monotonic()
            attempts = 0
            for attempt in range(1 + retries):
                mark = self._acks.mark()
                self._send(set_servo_command(servo, pulse_us, self.target_system, self.target_component,
                                             attempt))
                attempts += 1
                got = self._acks.wait(mavlink.MAV_CMD_DO_SET_SERVO, mark, timeout_s)
                if got is not None and got[0] == mavlink.MAV_RESULT_IN_PROGRESS:
                    got = self._acks.wait(mavlink.MAV_CMD_DO_SET_SERVO, got[1], timeout_s)  # the final ack
                if got is None:
                    continue
                result = got[0]
                took = time.monotonic() - start
                ok = result == mavlink.MAV_RESULT_ACCEPTED
                verb = 'accepted' if ok else f'rejected ({result_name(result)})'
                return ReleaseResult(ok, result, attempts, f'servo {servo} -> {pulse_us} us {verb} after '
                                     f'{attempts} attempt{"s" if attempts > 1 else ""} ({took:.2f} s)')
            took = time.monotonic() - start
            return ReleaseResult(False, NO_ACK, attempts, f'no ack after {attempts} attempts ({took:.1f} s)')
        finally:
            self._busy.release()

