"""Calling the graph's services for a command and turning their answers into an Outcome (plain Python).

A client is anything with rclpy's service_is_ready() and call_async(request) -> future (add_done_callback,
result()); the node builds the requests, this module only waits for and reads the answers.
"""
from __future__ import annotations

import threading
from typing import Callable, Dict, Optional

from kite_control.console.commands import Outcome

Finish = Callable[[Outcome], None]


def call(client, request, on_result: Callable, on_missing: Callable[[], None]) -> None:
    """on_result(response), or on_result(exception) if the call failed; on_missing() if there is no server."""
    if not client.service_is_ready():
        on_missing()
        return

    def done(fut):
        try:
            on_result(fut.result())
        except Exception as exc:
            on_result(exc)
    client.call_async(request).add_done_callback(done)


def call_simple(client, request, service: str, finish: Finish, read: Callable) -> None:
    """One service, one answer: finish(read(response)), or a refusal saying why there was none."""
    def result(r):
        finish(Outcome(False, f'failed: {r!r}') if isinstance(r, Exception) else read(r))
    call(client, request, result, lambda: finish(Outcome(False, f'{service} not available')))


def success_outcome(r) -> Outcome:
    """EStop (re-arm), std_srvs/SetBool and ReleaseCable answers: success and message."""
    return Outcome(bool(r.success), r.message)


def mode_outcome(r) -> Outcome:
    """SetMode's answer, with the mode the controller is now in."""
    return Outcome(bool(r.accepted), r.reason, {'mode': int(r.mode)})


class EstopJoin:
    """The E-STOP goes to the driver and the controller at once: one Outcome once both have answered,
    accepted if either stopped."""

    def __init__(self, finish: Finish):
        self._finish = finish
        self._parts: Dict[str, Optional[str]] = {'driver': None, 'controller': None}
        self._ok: Dict[str, bool] = {}
        self._lock = threading.Lock()

    def part(self, name: str, accepted: bool, text: str) -> None:
        with self._lock:
            self._parts[name], self._ok[name] = text, accepted
            if all(v is not None for v in self._parts.values()):
                message = f"driver: {self._parts['driver']}; controller: {self._parts['controller']}"
                self._finish(Outcome(any(self._ok.values()), message, {'driver_ok': self._ok['driver']}))

    def missing(self, name: str, service: str) -> Callable[[], None]:
        return lambda: self.part(name, False, f'{service} not available')

    def driver(self, r) -> None:
        """kite_interfaces/EStop's answer (or the exception of a failed call)."""
        if isinstance(r, Exception):
            self.part('driver', False, f'failed: {r!r}')
        else:
            self.part('driver', bool(r.success), f'{r.message} (faults 0x{r.fault_flags:x})')

    def controller(self, r) -> None:
        """SetMode STOP's answer (or the exception of a failed call)."""
        if isinstance(r, Exception):
            self.part('controller', False, f'failed: {r!r}')
        else:
            self.part('controller', bool(r.accepted), r.reason or ('STOP' if r.accepted else 'refused'))
