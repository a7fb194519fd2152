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
from kite_common.params import ParamSpec, dataclass_from_values, specs_from_dataclass
from kite_common.qos import STREAM
from kite_common.realtime import realtime_spec, request_realtime
from kite_common.timeutil import stamp_to_s
from kite_control.estimation import KALMAN_SPECS, LAG_SPECS, make_estimator
from kite_control.estimation.base import SensorSample, StateEstimate
from kite_interfaces.msg import WinchSensors, WinchState
from kite_model.phidgets import COUNTS_PER_REV
from kite_model.winch import WinchParams
from kite_model.winch_settings import WinchSettings

WINCH_SPECS = [
    ParamSpec('estimator', 'kalman', 'which estimator: lag (thesis 10.3.6) or kalman', choices=('lag', 'kalman')),
    *specs_from_dataclass(WinchSettings, 'winch.'),     # the winch block every node shares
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
        self._power_faults_reported = 0
        self._build()
        self.diagnostics = Diagnostics(self, self._report)

    def _winch(self) -> WinchParams:
        w = dataclass_from_values(WinchSettings, self.params.values, 'winch.')
        if w.counts_per_rev != COUNTS_PER_REV:    # the estimators' encoder model is the 1047's
            self.get_logger().error(f'winch.counts_per_rev {w.counts_per_rev} is not the {COUNTS_PER_REV} the '
                                    'estimators model: the cable length and speed will be wrong')
        return w.params()

    def _build(self) -> None:
        kind = self.params['estimator']
        prefix = kind + '.'
        settings = {n[len(prefix):]: v for n, v in self.params.values.items() if n.startswith(prefix)}
        self.estimator = make_estimator(kind, self._winch(), **settings)
        self._last = None
        self._power_faults_reported = 0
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
        out.cable_length_unverified = bool(msg.cable_length_unverified)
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
        faults = int(values.get('power_faults', 0))
        if faults > self._power_faults_reported:   # a fault of the estimate, not of the winch: say so
            new, self._power_faults_reported = faults - self._power_faults_reported, faults
            return WARN, (f'estimate fault: |T*v| beyond {self.estimator.name}.mech_power_bound_w '
                          f'({self.params[self.estimator.name + ".mech_power_bound_w"]:g} W) in {new} samples: '
                          'published not valid, not counted in the energies'), values
        if rate == 0:
            return WARN, 'no /winch/sensors', values
        if not values['valid']:
            return WARN, 'estimate not valid yet', values
        return OK, f'{self.estimator.name} estimating at {rate} Hz', values


def main(args=None) -> int:
    return run_node(EstimatorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
