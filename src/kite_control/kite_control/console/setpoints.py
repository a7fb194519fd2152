"""The controller's set-points as the page sees them, relayed through its rcl_interfaces parameter services
(plain Python: the clients are duck-typed, see console.services).

Discovered once from the node's own descriptors (list, describe, get), then their values refreshed at
each tick; set one at a time after the same check the page made.
"""
from __future__ import annotations

import threading
from typing import Callable, Dict, List, NamedTuple, Optional

from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters

from kite_control.console.commands import Command, Outcome
from kite_control.console.params import (
    ParamInfo,
    check_value,
    info_from_descriptor,
    parameter_msg,
    select_setpoints,
    value_from_msg,
)
from kite_control.console.services import Finish, call_simple

FORGET_AFTER_TICKS = 3   # one slow discovery round must not empty the page's set-points


class ParamClients(NamedTuple):
    """Clients of the controller's list_parameters, describe_parameters, get_parameters, set_parameters."""
    list: object
    describe: object
    get: object
    set: object


class SetpointRelay:
    """Every field is guarded by `lock` (shared with the node's frame building, which reads them under it)."""

    def __init__(self, clients: ParamClients, node_name: str, pattern: str, lock: threading.Lock,
                 log: Callable[[str], None] = print):
        self.clients, self.node_name, self.pattern = clients, node_name, pattern
        self._lock, self._log = lock, log
        self.params: Dict[str, ParamInfo] = {}
        self.version = 0
        self.sent_version = -1
        self.frame_at = 0.0
        self._describing = False
        self._missing = 0

    # --- for the frames (the caller holds the lock) -------------------------------------------------
    def to_json(self) -> List[dict]:
        return [i.to_json() for i in self.params.values()]

    def due(self, now_s: float) -> Optional[List[dict]]:
        """The set-points for this frame if they changed or a second has passed since they were sent."""
        if self.version != self.sent_version or now_s - self.frame_at > 1.0:
            self.sent_version, self.frame_at = self.version, now_s
            return self.to_json()
        return None

    # --- discovery and refresh (the node's 1 s timer) -------------------------------------------------
    def tick(self) -> None:
        c = self.clients
        if not (c.list.service_is_ready() and c.describe.service_is_ready() and c.get.service_is_ready()):
            self._missing += 1
            if self.params and self._missing >= FORGET_AFTER_TICKS:
                with self._lock:
                    self.params, self.version = {}, self.version + 1
            return
        self._missing = 0
        if self._describing:
            return
        if not self.params:
            self._describe()
        else:
            self._refresh_values()

    def _describe(self) -> None:
        self._describing = True

        def listed(fut):
            names = self._answer(fut, lambda r: list(r.result.names))
            if names is not None:
                d = self.clients.describe.call_async(DescribeParameters.Request(names=names))
                d.add_done_callback(lambda f: described(names, f))

        def described(names, fut):
            descs = self._answer(fut, lambda r: list(r.descriptors))
            if descs is not None:
                g = self.clients.get.call_async(GetParameters.Request(names=names))
                g.add_done_callback(lambda f: got(descs, f))

        def got(descs, fut):
            try:
                values = [value_from_msg(v) for v in fut.result().values]
                infos = [info_from_descriptor(d, v) for d, v in zip(descs, values, strict=False)]
                chosen = select_setpoints(infos, self.pattern)
                with self._lock:
                    self.params = {i.name: i for i in chosen}
                    self.version += 1
                self._log(f'set-points from {self.node_name}: {", ".join(self.params) or "none matched"}')
            finally:
                self._describing = False

        self.clients.list.call_async(ListParameters.Request()).add_done_callback(listed)

    def _answer(self, fut, read: Callable):
        """read(the call's response), or None and the discovery given up if the call failed."""
        try:
            return read(fut.result())
        except Exception:
            self._describing = False
            return None

    def _refresh_values(self) -> None:
        names = list(self.params)
        if not names:
            return

        def got(fut):
            try:
                values = [value_from_msg(v) for v in fut.result().values]
            except Exception:
                return
            with self._lock:
                changed = False
                for n, v in zip(names, values, strict=False):
                    if n in self.params and self.params[n].value != v:
                        self.params[n].value, changed = v, True
                if changed:
                    self.version += 1
        self.clients.get.call_async(GetParameters.Request(names=names)).add_done_callback(got)

    # --- the page's set_param command -----------------------------------------------------------------
    def set_param(self, cmd: Command, finish: Finish) -> None:
        with self._lock:
            info = self.params.get(cmd.args['name'])
        if info is None:
            finish(Outcome(False, f"{self.node_name} has no set-point '{cmd.args['name']}'"))
            return
        value, reason = check_value(info, cmd.args['value'])
        if reason:
            finish(Outcome(False, reason))
            return

        def result(r):
            res = r.results[0]
            if res.successful:
                with self._lock:
                    info.value = value
                    self.version += 1
                return Outcome(True, f'{info.name} = {value:g} {info.unit}'.strip(), {'value': value})
            return Outcome(False, res.reason or f'{self.node_name} refused {info.name} = {value:g}')
        call_simple(self.clients.set, SetParameters.Request(parameters=[parameter_msg(info, value)]),
                    f'{self.node_name}/set_parameters', finish, result)
