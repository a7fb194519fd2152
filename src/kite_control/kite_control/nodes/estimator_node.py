"""The estimator node: /winch/sensors -> /winch/state, one estimate per sensor message, stamp copied.

The estimator (parameter `estimator`: lag | kalman) and its settings are the core's ParamSpecs, here under
the prefixes `lag.` and `kalman.`; the winch model parameters are shared by both. Changing any of them
starts a fresh estimator. A message with a non-finite field is answered with the last estimate marked
invalid (the output stays one-to-one) and the reason is logged and shown on /diagnostics.

Nothing is lost and nothing but the messages counts: each wake-up drains the whole subscription queue
(the executor hands over one message per wake-up, slower than 125 Hz on a busy machine, or than a replay
at R = 10), and the estimate depends only on the message contents (header stamp, device event times),
never on the receive time or a clock. So replaying a bag's /winch/sensors into a fresh estimator
reproduces its /winch/state bit for bit, header included.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Dict, Optional

from rclpy.node import Node

from kite_common.diagnostics import ERROR, OK, WARN, Diagnostics
from kite_common.drain import drain
from kite_common.main import run_node
from kite_common.node_params import ParamTable
from kite_common.params import ParamSpec
from kite_common.qos import STREAM
from kite_common.realtime import realtime_spec, request_realtime
from kite_common.timeutil import stamp_to_s
from kite_control.estimation import KALMAN_SPECS, LAG_SPECS, make_estimator
from kite_control.estimation.base import SensorSample, StateEstimate
from kite_interfaces.msg import WinchSensors, WinchState
from kite_model.winch import THESIS_WINCH, WinchParams

_M = THESIS_WINCH.main
WINCH_SPECS = [
    ParamSpec('estimator', 'kalman', 'which estimator: lag (thesis 10.3.6) or kalman', choices=('lag', 'kalman')),
    ParamSpec('gear_ratio', THESIS_WINCH.gear_ratio, 'GR, motor revs per capstan rev (48/14, 60/18 or 2)', 0.1, 50.0),
    ParamSpec('capstan_radius_m', THESIS_WINCH.capstan_radius_m, 'capstan radius CR, m', 0.001, 1.0),
    ParamSpec('main_resistance_ohm', _M.resistance_ohm, 'main motor armature resistance, ohm', 0.001, 10.0),
    ParamSpec('main_k_e_vs_per_rad', _M.k_e_vs_per_rad, 'main motor back-emf constant, V*s/rad', 1e-4, 10.0),
    ParamSpec('main_k_t_nm_per_a', _M.k_t_nm_per_a, 'main motor torque constant, N*m/A', 1e-4, 10.0),
    ParamSpec('main_friction_nms_per_rad', _M.friction_nms_per_rad, 'main motor viscous friction b, N*m*s/rad',
              0.0, 1.0),
    ParamSpec('main_inertia_kgm2', _M.inertia_kgm2, 'inertia on the motor shaft J, kg*m^2', 1e-7, 1.0),
    realtime_spec(20),
]
SETTING_SPECS = ([dataclasses.replace(s, name='lag.' + s.name) for s in LAG_SPECS]
                 + [dataclasses.replace(s, name='kalman.' + s.name) for s in KALMAN_SPECS])
# sensor faults that make the inputs untrustworthy: the estimate is published but marked invalid
_UNTRUSTED = (WinchSensors.FAULT_ENCODER_STALE | WinchSensors.FAULT_SENSOR_RANGE
              | WinchSensors.FAULT_DEVICE_DETACHED)
_STATE_FIELDS = [f.name for f in dataclasses.fields(StateEstimate) if f.name != 't_s']


def sample_from_msg(msg: WinchSensors) -> SensorSample:
    return SensorSample(
        t_s=stamp_to_s(msg.header.stamp), encoder_count=int(msg.encoder_count),
        encoder_event_time_s=msg.encoder_event_time_s, main_current_a=msg.main_current_a,
        storage_current_a=msg.storage_current_a, battery_voltage_v=msg.battery_voltage_v,
        main_applied_voltage_v=msg.main_applied_voltage_v, storage_applied_voltage_v=msg.storage_applied_voltage_v)


def bad_field(sample: SensorSample) -> Optional[str]:
    for f in dataclasses.fields(sample):
        v = getattr(sample, f.name)
        if isinstance(v, float) and not math.isfinite(v):
            return f'{f.name} = {v!r} is not a finite number'
    return None


class EstimatorNode(Node):
    def __init__(self):
        super().__init__('estimator')
        self.params = ParamTable(self, WINCH_SPECS + SETTING_SPECS, on_change=lambda _c: self._build())
        self.scheduling = request_realtime(self.params['realtime_priority'], all_threads=True)  # every sample
        self.get_logger().info(f'scheduling: {self.scheduling}')
        self._pub = self.create_publisher(WinchState, '/winch/state', STREAM)
        self._sub = self.create_subscription(WinchSensors, '/winch/sensors', self._on_wake, STREAM)
        self._count = 0
        self._count_at_report = 0
        self._bad = 0
        self._last_bad = ''
        self._last: Optional[StateEstimate] = None
        self._build()
        self.diagnostics = Diagnostics(self, self._report)

    def _winch(self) -> WinchParams:
        p = self.params
        main = dataclasses.replace(
            THESIS_WINCH.main, resistance_ohm=p['main_resistance_ohm'], k_e_vs_per_rad=p['main_k_e_vs_per_rad'],
            k_t_nm_per_a=p['main_k_t_nm_per_a'], friction_nms_per_rad=p['main_friction_nms_per_rad'],
            inertia_kgm2=p['main_inertia_kgm2'])
        return dataclasses.replace(THESIS_WINCH, main=main, gear_ratio=p['gear_ratio'],
                                   capstan_radius_m=p['capstan_radius_m'])

    def _build(self) -> None:
        kind = self.params['estimator']
        prefix = kind + '.'
        settings = {n[len(prefix):]: v for n, v in self.params.values.items() if n.startswith(prefix)}
        self.estimator = make_estimator(kind, self._winch(), **settings)
        self._last = None
        self.get_logger().info(f'estimator {kind} (fresh) with {settings}')

    MAX_DRAIN = 1000  # per wake-up, so that timers (/diagnostics) still get their turn

    def _on_wake(self, msg: WinchSensors) -> None:
        self._on_sensors(msg)
        for queued, _info in drain(self._sub, raw=False, limit=self.MAX_DRAIN):
            self._on_sensors(queued)

    def _on_sensors(self, msg: WinchSensors) -> None:
        self._count += 1
        sample = sample_from_msg(msg)
        reason = bad_field(sample)
        est = None
        if reason is None:
            try:
                est = self.estimator.update(sample)
            except (ValueError, ArithmeticError) as exc:  # keep running; say what the input was
                reason = f'estimator refused the sample: {exc}'
        if reason is not None:
            self._bad += 1
            self._last_bad = reason
            self.get_logger().error(f'bad /winch/sensors message: {reason}', throttle_duration_sec=1.0)
        out = WinchState(header=msg.header)
        if est is not None:
            self._last = est
        if self._last is not None:
            for name in _STATE_FIELDS:
                setattr(out, name, getattr(self._last, name))
        out.estimator = self.estimator.name
        out.valid = bool(est is not None and est.valid and not (msg.fault_flags & _UNTRUSTED))
        self._pub.publish(out)

    def _report(self):
        rate = self._count - self._count_at_report  # the period is 1 s
        self._count_at_report = self._count
        values: Dict[str, object] = {'estimator': self.estimator.name, 'rate_hz': rate, 'samples': self._count,
                                     'valid': bool(self._last and self._last.valid), 'bad_samples': self._bad}
        values.update(getattr(self.estimator, 'stats', {}))
        if self._last_bad:
            values['last_bad_sample'] = self._last_bad
            self._last_bad = ''
            return ERROR, 'bad sensor messages received', values
        if rate == 0:
            return WARN, 'no /winch/sensors', values
        if not values['valid']:
            return WARN, 'estimate not valid yet', values
        return OK, f'{self.estimator.name} estimating at {rate} Hz', values


def main(args=None) -> int:
    return run_node(EstimatorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
