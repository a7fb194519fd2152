"""The winch driver lifecycle node `winch_driver`: the hardware boundary and the last line of safety.

Thin ROS shell around kite_winch_driver.core (backend + safety state machine). Lifecycle as in
ros2_control: configure opens the devices, activate engages the outputs at neutral, deactivate
returns to neutral, cleanup closes. With autostart (default) it configures and activates itself.
"""
from __future__ import annotations

import math
import threading
import time
from dataclasses import replace
from typing import Optional

from rclpy.lifecycle import Node as LifecycleNode
from rclpy.lifecycle import State, TransitionCallbackReturn
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import BatteryState, JointState

from kite_common.diagnostics import ERROR, WARN, Diagnostics
from kite_common.main import run_node
from kite_common.node_params import ParamTable
from kite_common.qos import STREAM
from kite_common.realtime import request_realtime
from kite_interfaces.msg import WinchCommand, WinchSensors
from kite_interfaces.srv import EStop
from kite_winch_driver.backends.base import BackendError, available, load_backend
from kite_winch_driver.calibration import wire_pulses
from kite_winch_driver.core import DriverCore
from kite_winch_driver.driver_params import DRIVER_PARAMS, safety_settings
from kite_winch_driver.nodes.driver_messages import JointStates, battery_msg, safety_report, sensors_msg
from kite_winch_driver.nodes.field_services import FieldServices
from kite_winch_driver.safety import FAULT_NAMES, Outputs, Readings


def wire_bounds(limits, reversed_: bool):
    """A channel's widest pulse range as the board must allow it (mirrored about 1500 us when reversed)."""
    lo, hi = limits.bounds(overdrive=True)
    return (3000.0 - hi, 3000.0 - lo) if reversed_ else (lo, hi)

# Commands: keep only the newest; best effort matches reliable and best-effort publishers alike.
COMMAND_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT)
WATCHDOG_MARGIN_S = 0.001   # the watchdog timer fires this long after the timeout (neutral at once, not next frame)


def _backend_params():
    specs, seen = [], set()
    for name in sorted(available()):
        try:
            cls = load_backend(name)
        except BackendError:
            continue
        for spec in cls.PARAMS:
            if spec.name not in seen:
                seen.add(spec.name)
                specs.append(spec)
    return specs


class WinchDriver(LifecycleNode):
    def __init__(self):
        super().__init__('winch_driver')
        # any backend registered under the entry point group is a valid choice, not only the two of ours
        specs = [replace(p, choices=tuple(sorted(set(p.choices) | set(available())))) if p.name == 'backend' else p
                 for p in DRIVER_PARAMS]
        self.params = ParamTable(self, specs + _backend_params(), on_change=self._on_params)
        self.scheduling = request_realtime(self.params['realtime_priority'], all_threads=True)
        self.get_logger().info(f'scheduling: {self.scheduling}')
        self.core: Optional[DriverCore] = None
        self.backend_error = ''
        self._estop_pending: Optional[str] = None
        self._last_out = Outputs()
        self._last_encoder_events = -1
        self._last_sensor_pub = 0.0
        self._joints = JointStates()
        self._device_timers = []   # not self._timers: rclpy's Node keeps its own timer list under that name
        self._watchdog_timer = None
        self.estop_neutral_ms = math.nan   # last e-stop: request callback entered -> neutral frame published
        self.sensors_pub = self.create_publisher(WinchSensors, '/winch/sensors', STREAM)
        self.joint_pub = self.create_publisher(JointState, '/winch/joint_states', STREAM)
        self.battery_pub = self.create_publisher(BatteryState, '/winch/battery', 10)
        self.create_subscription(WinchCommand, '/winch/command', self._on_command, COMMAND_QOS)
        self.create_service(EStop, '~/estop', self._on_estop)
        self.diagnostics = Diagnostics(self, self._report, hardware_id='winch')
        self.field = FieldServices(self)
        # a trip seen on a backend thread (Phidget events) is written by the executor, woken at once
        self._spin_thread: Optional[int] = None
        self._urgent_gc = self.create_guard_condition(self._on_urgent)
        if self.params['autostart']:
            self._autostart_timer = self.create_timer(0.05, self._autostart)

    # ---- lifecycle --------------------------------------------------------------------------
    def _autostart(self) -> None:
        state = self._state_machine.current_state[1]
        if state == 'unconfigured':
            self._autostart_timer.timer_period_ns = int(self.params['configure_retry_s'] * 1e9)
            self.trigger_configure()
        if self._state_machine.current_state[1] == 'inactive':
            self.trigger_activate()
        if self._state_machine.current_state[1] == 'active':
            self._autostart_timer.cancel()

    def on_configure(self, state: State) -> TransitionCallbackReturn:
        values = dict(self.params.values)
        settings, notes = safety_settings(values)
        for note in notes:
            self.get_logger().warning(note)
        values['main_limits'] = wire_bounds(settings.main_limits, settings.polarity.main_servo_reversed)
        values['storage_limits'] = wire_bounds(settings.storage_limits, settings.polarity.storage_servo_reversed)
        log = self.get_logger()
        try:
            backend = load_backend(values['backend'])()
            core = DriverCore(backend, settings, clock=time.monotonic, on_fault=self._on_fault,
                              on_sensors=self._on_sensors, on_log=lambda line: log.info(line),
                              urgent=self._urgent_write)
            backend.configure(values, core, node=self)
        except BackendError as exc:
            self.backend_error = f"configure failed (backend '{values['backend']}'): {exc}"
            log.error(self.backend_error)
            self.diagnostics.publish_now()
            return TransitionCallbackReturn.FAILURE
        self.core, self.backend_error = core, ''
        self.field.on_configured(core)
        if self._estop_pending:
            core.estop(self._estop_pending)
        # the watchdog timer is reset by every command: it fires only when commands stop (no polling)
        self._watchdog_timer = self.create_timer(settings.watchdog_timeout_s + WATCHDOG_MARGIN_S, self._on_check)
        self._device_timers = [self.create_timer(settings.servo_frame_s, self._on_frame), self._watchdog_timer,
                               self.create_timer(self.params['battery_publish_period_s'], self._publish_battery)]
        log.info(f"configured with backend '{values['backend']}'")
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: State) -> TransitionCallbackReturn:
        try:
            self.core.activate()
        except BackendError as exc:
            self.backend_error = f'activate failed: {exc}'
            self.get_logger().error(self.backend_error)
            self.diagnostics.publish_now()
            return TransitionCallbackReturn.FAILURE
        self.backend_error = ''
        self.get_logger().info('active: outputs engaged at neutral, waiting for a WinchCommand with arm=true')
        return super().on_activate(state)

    def on_deactivate(self, state: State) -> TransitionCallbackReturn:
        self.core.deactivate()
        self.field.save('driver deactivated')
        return super().on_deactivate(state)

    def on_cleanup(self, state: State) -> TransitionCallbackReturn:
        self._close()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: State) -> TransitionCallbackReturn:
        self._close()
        return TransitionCallbackReturn.SUCCESS

    def before_exit(self) -> None:
        self._close()
        self.field.close()

    def _close(self) -> None:
        for timer in self._device_timers:
            self.destroy_timer(timer)
        self._device_timers = []
        self._watchdog_timer = None
        if self.core is not None:
            self.core.end_jog('jog aborted: the driver is closing')
            self.core.watchdog.stop()
            self.core.safety.deactivate()
            self.core.backend.close()
            self.field.on_closed()
            self.core = None

    def _on_params(self, changed) -> None:
        if self.core is not None:
            settings, notes = safety_settings(self.params.values)
            for note in notes:
                self.get_logger().warning(note)
            self.core.update_settings(settings)
            if self._watchdog_timer is not None:
                self._watchdog_timer.timer_period_ns = int((settings.watchdog_timeout_s + WATCHDOG_MARGIN_S) * 1e9)
                self._watchdog_timer.reset()
        self.field.after_change()

    # ---- inputs ---------------------------------------------------------------------------
    def _on_command(self, msg: WinchCommand) -> None:
        if self.core is None:
            return
        refused = self.core.command(msg.main_voltage_v, msg.storage_voltage_v, msg.arm, msg.sequence)
        if self._watchdog_timer is not None:
            self._watchdog_timer.reset()
        if refused:
            self.get_logger().warning(refused, throttle_duration_sec=1.0)

    def _on_estop(self, request: EStop.Request, response: EStop.Response) -> EStop.Response:
        t_request = time.monotonic()
        origin = request.origin or 'unknown'
        if self.core is None:
            if request.rearm:
                self._estop_pending = None
                response.success, response.message = True, 'not configured: nothing latched'
            else:
                self._estop_pending = origin
                response.success, response.message = True, 'not configured: outputs not engaged; e-stop latched'
            return response
        if request.rearm:
            ok, message, faults = self.core.rearm(origin)
            if ok:
                self._estop_pending = None
        else:
            ok, message, faults = self.core.estop(origin)        # neutral written (published) inside
            self.estop_neutral_ms = (self.core.estop_written_at - t_request) * 1000.0
            message += f' ({self.estop_neutral_ms:.2f} ms after the request reached the driver)'
        line = f"{'rearm' if request.rearm else 'e-stop'} from {origin}: {message}"
        if ok and request.rearm:
            self.get_logger().info(line)
        else:
            self.get_logger().warning(line)
        response.success, response.message, response.fault_flags = ok, message, faults
        self.diagnostics.publish_now()
        return response

    # ---- outputs --------------------------------------------------------------------------
    def _urgent_write(self) -> None:
        if threading.get_ident() == self._spin_thread and self.core is not None:
            self.core.write_latest()
        else:
            self._urgent_gc.trigger()

    def _on_urgent(self) -> None:
        if self.core is not None:
            self.core.write_latest()

    def _on_frame(self) -> None:
        self._spin_thread = threading.get_ident()
        if self.core is None:
            return
        self._last_out = self.core.frame()
        with self.core.lock:
            readings = self.core.safety.readings
            if readings.encoder_events != self._last_encoder_events:
                self._last_encoder_events = readings.encoder_events
                self._publish_joint(readings)      # at the frame rate: a state view, not the event stream
        # keep /winch/sensors alive (fault bits) when the encoder is silent
        if time.monotonic() - self._last_sensor_pub > 0.1:
            with self.core.lock:
                readings = self.core.safety.readings
                self._publish_sensors(readings, self._last_out)

    def _on_check(self) -> None:
        if self.core is not None:
            self.core.check()

    def _on_fault(self, bit: int, cause: str) -> None:
        self.get_logger().error(f'fault {FAULT_NAMES.get(bit, bit)}: {cause}; outputs neutral')
        self.diagnostics.publish_now()
        if self.core is not None:
            self._publish_sensors(self.core.safety.readings, self.core.safety.outputs)

    def _on_sensors(self, readings: Readings, outputs: Outputs) -> None:
        self._publish_sensors(readings, outputs)

    def _publish_sensors(self, r: Readings, out: Outputs) -> None:
        self._last_sensor_pub = time.monotonic()
        faults = self.core.safety.faults if self.core is not None else out.faults
        core = self.core
        wire = (wire_pulses(core.safety.settings, out.main_pulse_us, out.storage_pulse_us) if core is not None
                else (out.main_pulse_us, out.storage_pulse_us))
        unverified = core is not None and core.reference.unverified
        self.sensors_pub.publish(sensors_msg(r, out, faults, self.params['winch.counts_per_rev'], self._stamp(),
                                             wire, unverified))

    def _publish_joint(self, r: Readings) -> None:
        self.joint_pub.publish(self._joints.msg(r, self.params['joint_name'], self.params['winch.counts_per_rev'],
                                                self.params['winch.k_t_nm_per_a'], self._stamp()))

    def _publish_battery(self) -> None:
        if self.core is not None:
            self.battery_pub.publish(battery_msg(self.core.safety.readings.battery_v, self.params['battery_min_v'],
                                                 self._stamp()))

    def reset_joint_speed(self) -> None:
        """The count jumped (a new cable-length reference): no speed from the difference across it."""
        self._joints = JointStates()

    def _stamp(self):
        return self.get_clock().now().to_msg()

    def _report(self):
        state = self._state_machine.current_state[1]
        values = {'state': state, 'backend': self.params['backend'], 'scheduling': self.scheduling,
                  'estop_neutral_ms': f'{self.estop_neutral_ms:.2f}'}
        if self.core is None:
            level = ERROR if self.backend_error else WARN
            return self.field.report(level, self.backend_error or f'{state}: no devices open', values)
        if self.backend_error and state != 'active':
            return self.field.report(ERROR, self.backend_error, values)
        return self.field.report(*safety_report(self.core.safety, values))


def main(args=None) -> int:
    return run_node(WinchDriver, args)


if __name__ == '__main__':
    raise SystemExit(main())
