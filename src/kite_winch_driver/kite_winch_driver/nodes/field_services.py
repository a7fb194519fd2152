"""The driver node's field-day wiring (thin): the tighten-only parameter guard, /winch_driver/set_cable_length,
/winch_driver/jog, the persisted cable length and what /diagnostics adds for them. The logic is plain Python:
limit_guard, cable_reference, cable_store, jog, polarity.
"""
from __future__ import annotations

import math
import time
from typing import Dict, Optional, Tuple

from rcl_interfaces.msg import SetParametersResult

from kite_common.diagnostics import OK, WARN
from kite_interfaces.msg import ControllerStatus
from kite_interfaces.srv import SetCableLength
from kite_winch_driver import cable_store, limit_guard
from kite_winch_driver.driver_params import DRIVER_PARAMS, cable_settings
from kite_winch_driver.nodes.jog_server import JogServer


class FieldServices:
    def __init__(self, node):
        self.node = node
        self.profile = limit_guard.profile_values(node.params.values)   # the start-up (profile) values
        self.defaults = {p.name: p.default for p in DRIVER_PARAMS}
        self.cable = cable_settings(node.params.values)
        self.keeper: Optional[cable_store.CableKeeper] = None
        self.store_note = 'not kept (cable.store_path empty)'
        self._phase: Optional[Tuple[int, int]] = None
        # rclpy calls the newest callback first: this one refuses before the ParamTable takes the values
        node.add_on_set_parameters_callback(self._guard)
        node.create_service(SetCableLength, '~/set_cable_length', self._on_set_length)
        self.jog = JogServer(node, node.get_fully_qualified_name() + '/jog', lambda: node.core)
        node.create_subscription(ControllerStatus, '/controller/status', self._on_status, 10)
        node.create_timer(self.cable.save_period_s, self._tick)

    # ---- parameters ---------------------------------------------------------------------------------
    def _guard(self, params) -> SetParametersResult:
        core = self.node.core
        changes = {p.name: p.value for p in params}
        why = limit_guard.refusal(changes, self.node.params.values, core is not None and core.safety.active,
                                  DRIVER_PARAMS)
        if why:
            self.node.get_logger().warning(f'refused: {why}')
            return SetParametersResult(successful=False, reason=why)
        return SetParametersResult(successful=True)

    def limits_note(self) -> str:
        looser = limit_guard.looser_than_profile(self.profile, self.node.params.values)
        return 'limits differ from the profile: ' + ', '.join(looser) if looser else ''

    def after_change(self) -> None:
        note = self.limits_note()
        if note:
            self.node.get_logger().warning(note)

    # ---- the cable length ---------------------------------------------------------------------------
    def on_configured(self, core) -> None:
        """Say which calibration and polarity the driver runs with; restore the persisted length (unverified)."""
        v = self.node.params.values
        set_ = {k: v[k] for k in sorted(v) if k.startswith(('calibration.', 'polarity.')) and v[k] != self.defaults[k]}
        self.node.get_logger().info('calibration and polarity: ' + (', '.join(f'{k} {x!r}' for k, x in set_.items())
                                                                   or 'the datasheet constants, no sensor reversed'))
        failsafe = core.backend.report().get('hardware_failsafe', '')
        if failsafe:     # said at configure: a board without it is named before anyone tries to activate
            log = self.node.get_logger()
            (log.warning if failsafe.startswith('OFF') else log.info)(f'hardware failsafe {failsafe}')
        path = self.cable.store_path
        if not path:
            self.node.get_logger().warning('cable.store_path is empty: the cable length is not kept across restarts; '
                                           'set it with set_cable_length')
            return
        try:
            rec = cable_store.load(path)
        except ValueError as exc:
            rec = None
            self.node.get_logger().error(f'{exc}; starting from count 0')
        self.keeper = cable_store.CableKeeper(cable_store.CableStore(path), self.cable.save_period_s)
        self.store_note = f'kept in {path}'
        if rec is None:
            self.node.get_logger().warning(f'no cable length in {path}: length 0 at the first count; set it with '
                                           'set_cable_length')
            return
        note = f"{path}: {rec['length_m']:.2f} m saved {rec.get('saved_at', '?')} ({rec.get('reason', '?')})"
        with core.lock:
            core.reference.restore(float(rec['length_m']), note)
        self.node.get_logger().warning(f'cable length restored from {note}: UNVERIFIED until the operator confirms '
                                       'it (set_cable_length confirm:=true) or sets it')

    def save(self, reason: str) -> None:
        core = self.node.core
        if self.keeper is not None and core is not None:
            with core.lock:
                self.keeper.maybe_save(time.monotonic(), core.reference, reason)

    def close(self) -> None:
        self.jog.close()

    def on_closed(self) -> None:
        self.save('driver closing')
        if self.keeper is not None:
            self.keeper.store.close()
            self.keeper = None

    def _tick(self) -> None:
        self.save('')

    def _on_status(self, msg: ControllerStatus) -> None:
        phase = (int(msg.mode), int(msg.phase))
        if phase != self._phase:
            self._phase = phase
            self.save(f'controller {msg.mode_name} phase {msg.phase}')

    def _on_set_length(self, req: SetCableLength.Request, res: SetCableLength.Response):
        core, origin = self.node.core, req.origin or 'unknown'
        if core is None:
            res.success, res.message, res.length_m = False, 'refused: the driver is not configured', math.nan
            return res
        ok, message = core.set_cable_length(float(req.length_m), bool(req.confirm), self.cable.max_length_m)
        res.success, res.message, res.length_m = ok, message, core.reference.length_m()
        if ok:
            self.node.reset_joint_speed()
            self.save(f'set_cable_length by {origin}')
            self.node.get_logger().info(f'set_cable_length from {origin}: {message}')
        else:
            self.node.get_logger().warning(f'set_cable_length from {origin}: {message}')
        self.node.diagnostics.publish_now()
        return res

    # ---- /diagnostics -------------------------------------------------------------------------------
    def report(self, level: int, message: str, values: Dict[str, object]) -> Tuple[int, str, Dict[str, object]]:
        core = self.node.core
        if core is not None:
            values.update(core.backend.report())
            ref, pol = core.reference, core.jogs.polarity
            length = ref.length_m()
            known = math.isfinite(length)
            values.update(cable_length_m=f'{length:.2f}' if known else 'unknown (no encoder position yet)',
                          cable_count=ref.count,
                          cable_length_unverified=ref.unverified, cable_length_store=self.store_note,
                          polarity_check=f'{pol.status}: {pol.why}', frame_stalls=core.watchdog.stalls)
            if ref.unverified:
                values['cable_length_restored_from'] = ref.restored_from
        note = self.limits_note()
        values['limits'] = note or 'as the profile'
        if note:
            return max(level, WARN), (f'{message}; {note}' if message and level != OK else note), values
        return level, message, values
