"""The sim node: steps the plant in real time and stands in for the hardware (thesis Ch 8 hardware).

It publishes what the Phidgets would report (/hw/encoder, /hw/analog), takes the servo pulses
(/hw/servo), speaks MAVLink 2 as the MP2028 (kite_sim.mavlink_emulator), publishes /sim/truth and
offers /sim/inject_fault and /sim/reset. All physics is in kite_sim.plant; this is wiring.
"""
# No `from __future__ import annotations`: rclpy passes TimerInfo only to a parameter annotated with the class.
import gc
import math
import sys
import time
from typing import Optional

from rclpy.clock import Clock, ClockType
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.node import Node
from rclpy.timer import TimerInfo
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from kite_common.diagnostics import ERROR, OK, WARN, Diagnostics
from kite_common.main import run_node
from kite_common.node_params import ParamTable
from kite_common.params import ParamSpec
from kite_common.qos import STREAM
from kite_interfaces.msg import HwAnalog, HwEncoder, HwServo, SimTruth
from kite_interfaces.srv import SimFault
from kite_model.rc_pulse import NEUTRAL_US
from kite_sim.nodes import autopilot_link, fault_service
from kite_sim.nodes.hw_messages import analog_msg, encoder_msg, position_msg
from kite_sim.nodes.scheduling import ask_cpu
from kite_sim.nodes.step_schedule import StepSchedule
from kite_sim.nodes.truth_msg import fill_truth, set_received_pulses
from kite_sim.position_reports import PositionReports
from kite_sim.sabertooth import check_pulse

SPECS = [
    ParamSpec('scenario', 'baseline', 'scenario name (src/kite_sim/scenarios) or path to a YAML file; '
              'a change takes effect on /sim/reset'),
    ParamSpec('set', [''], 'dotted scenario overrides, e.g. wind.speed_mps=24 (empty entries ignored); '
              'a change takes effect on /sim/reset'),
    ParamSpec('step_period_s', 0.01, 'fixed real-time step of the plant (physics sub-steps inside)', 0.001, 0.1,
              read_only=True),
    ParamSpec('late_threshold_s', 0.005, 'a step that starts later than this after its due time is late',
              0.0001, 0.1),
    ParamSpec('analog_rate_hz', 125.0, 'InterfaceKit analog input rate on /hw/analog', 1.0, 1000.0, read_only=True),
    ParamSpec('truth_rate_hz', 50.0, '/sim/truth rate', 1.0, 500.0, read_only=True),
    ParamSpec('pulse_timeout_s', 0.06, 'no /hw/servo for this long (three 20 ms frames): no pulses reach the '
              'Sabertooth, whose own R/C timeout then stops the motors', 0.02, 5.0),
    ParamSpec('mavlink_url', 'udpout:127.0.0.1:14550', 'pymavlink connection of the emulated MP2028',
              read_only=True),
    ParamSpec('telemetry_rate_hz', 5.0, 'ATTITUDE, VFR_HUD, GLOBAL_POSITION_INT, SYS_STATUS rate (MP2028: 5 Hz)',
              0.1, 100.0),
    ParamSpec('release_servo', 9, 'autopilot servo number wired to the tether release', 1, 255),
    ParamSpec('spoiler_actuator', 1, 'MAV_CMD_DO_SET_ACTUATOR index of the spoiler', 1, 6),
    ParamSpec('home_lat_deg', -37.47, 'latitude of the winch: the scenario site.lat_deg unless `set` gives one '
              '(default Riddell Airfield, thesis 10.4, approximate); a change takes effect on /sim/reset', -90.0, 90.0),
    ParamSpec('home_lon_deg', 144.68, 'longitude of the winch (scenario site.lon_deg)', -180.0, 180.0),
    ParamSpec('home_alt_m', 300.0, 'altitude of the winch above mean sea level (scenario site.alt_m)', -500.0, 9000.0),
    ParamSpec('realtime_priority', 10, 'SCHED_FIFO priority of the node\'s threads (0: normal scheduling); needs '
              'CAP_SYS_NICE, else `nice` is tried', 0, 99, read_only=True),
    ParamSpec('nice', -10, 'niceness of the stepping thread when it is not real-time (below 0 needs CAP_SYS_NICE)',
              -20, 19, read_only=True),
    ParamSpec('start_airborne', False, 'start with the glider already flying on the tether (kite up --mode); the '
              'flight is held (plant not stepped, winch locked) until the first engaged, non-neutral main pulse, so '
              'the controller takes over the start the batch runner simulates'),
]
NEUTRAL_TOLERANCE_US = 0.5   # a main pulse further than this from 1500 us is a drive command


def _load_plant(scenario: str, overrides, airborne: bool, home):
    from kite_sim.plant import Plant
    from kite_sim.scenario import load_scenario
    # the home position is the scenario's site, so /sim/truth and MAVLink agree; `set` still wins
    site = [f'site.{key}={value!r}' for key, value in zip(('lat_deg', 'lon_deg', 'alt_m'), home, strict=True)]
    plant = Plant(load_scenario(scenario, site + [o for o in overrides if o.strip()]))
    plant.encoder.set_reversed(plant.scenario.encoder_reversed)    # sensors.encoder_reversed (a wiring fault)
    if airborne:
        plant.launch_airborne()
    return plant


class SimNode(Node):
    def __init__(self):
        super().__init__('sim')
        self.p = ParamTable(self, SPECS, on_change=self._on_params)
        self.scheduling = ask_cpu(self.get_logger(), self.p['realtime_priority'], self.p['nice'])
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.plant = None
        self.load_error = ''
        self._faults = 0            # what we injected, for a plant truth without active_faults
        self._servo: Optional[HwServo] = None
        self._servo_rx_s = -math.inf
        self._winch_held = False    # airborne start: winch locked until the controller drives it
        self._reports = PositionReports()
        self._counts = {'encoder': 0, 'analog': 0, 'analog_withheld': 0, 'truth': 0, 'servo': 0, 'servo_refused': 0,
                        'resets': 0}
        self._start_s = time.monotonic()
        self._sim_t0 = 0.0
        self._work_max_s = {}

        self.pub_encoder = self.create_publisher(HwEncoder, '/hw/encoder', STREAM)
        self.pub_analog = self.create_publisher(HwAnalog, '/hw/analog', STREAM)
        self.pub_truth = self.create_publisher(SimTruth, '/sim/truth', STREAM)
        self.create_subscription(HwServo, '/hw/servo', self._on_servo, STREAM)
        self.create_service(SimFault, '/sim/inject_fault', self._on_fault)
        self.create_service(Trigger, '/sim/reset', self._on_reset)

        self.emulator = autopilot_link.open_emulator(self.p)
        self._restart_plant()

        self._make_timers()
        self.diagnostics = Diagnostics(self, self._report, hardware_id='kite_sim')
        self.get_logger().info(f"sim up: scenario {self.p['scenario']!r}, step {self.p['step_period_s']} s, "
                               f"MAVLink on {self.p['mavlink_url']}")

    # ---- set-up ----------------------------------------------------------------------------
    def _restart_plant(self) -> str:
        """(Re)load the scenario; on failure keep what runs now and say why."""
        try:
            plant = _load_plant(self.p['scenario'], self.p['set'], self.p['start_airborne'],
                                (self.p['home_lat_deg'], self.p['home_lon_deg'], self.p['home_alt_m']))
        except Exception as exc:  # a bad file, key or value: the node keeps running and reports it
            self.load_error = f"scenario {self.p['scenario']!r} with overrides {self.p['set']!r}: {exc}"
            self.get_logger().error(f'cannot load {self.load_error}')
            return self.load_error
        self.plant, self.load_error, self._faults = plant, '', 0
        # airborne start: the flight waits for the controller's first drive pulse (why: docs/sim.md, start_airborne)
        self._winch_held = bool(self.p['start_airborne'] or plant.scenario.raw['sim']['start'] == 'airborne')
        self._reports.reset()
        plant.lock_winch(self._winch_held)
        if self._winch_held:
            self.get_logger().info('airborne start: flight held (winch locked) until the first engaged, '
                                   'non-neutral main pulse')
        self._sim_t0 = plant.t - (time.monotonic() - self._start_s)
        self.emulator.set_plant(plant)
        return ''

    def _make_timers(self) -> None:
        # rates are read-only: timers made once (not self._timers: rclpy's Node keeps its own list under that name)
        self.schedule = StepSchedule(self.p['step_period_s'], self.p['late_threshold_s'])
        self._step_timers = [
            self.create_timer(self.p['step_period_s'], self._on_step, clock=self._steady),
            self.create_timer(1.0 / self.p['analog_rate_hz'], self._on_analog, clock=self._steady),
            self.create_timer(1.0 / self.p['truth_rate_hz'], self._on_truth, clock=self._steady),
        ]

    def _on_params(self, changed) -> None:
        if 'late_threshold_s' in changed:
            self.schedule.late_threshold_s = changed['late_threshold_s']  # applies to steps from now on
        autopilot_link.apply_params(self.emulator, changed)

    # ---- the real-time step ------------------------------------------------------------------
    def _on_step(self, info: TimerInfo) -> None:
        verdict = self.schedule.record(info.expected_call_time.nanoseconds, self._steady.now().nanoseconds)
        now = time.monotonic()
        try:
            self._step(verdict, now)
        finally:
            self._worked('step', now)

    def _worked(self, kind: str, t0: float) -> None:
        """Longest callback of each kind: what a late step waited behind (shown on /diagnostics)."""
        dt = time.monotonic() - t0
        if dt > self._work_max_s.get(kind, 0.0):
            self._work_max_s[kind] = dt

    def _step(self, verdict, now: float) -> None:
        if self.plant is None:
            return  # no plant, no autopilot: the link stays silent
        try:
            self._apply_pulses(now)
            # skipped periods are stepped too, so simulated time keeps up with the wall clock
            if not self._winch_held:
                self.plant.step(verdict.periods * self.p['step_period_s'])
                if self._publish_encoder():   # first: a position report carries the step's end time
                    self._reports.events_published(now)
            else:   # held: the world waits, its clock runs (device times keep rising, as on a still winch)
                self.plant.t += verdict.periods * self.p['step_period_s']
            if self._reports.due(now, self._winch_held, self._driven(now)):
                self._report_position()
        except (ValueError, ArithmeticError) as exc:  # the model left its validity: stop, say why, await reset
            self.load_error = f'plant stopped at t = {self.plant.t:.3f} s: {exc}'
            self.get_logger().error(f'{self.load_error}; /sim/reset restarts the scenario')
            self.plant = None
            self.diagnostics.publish_now()
            return
        self.emulator.poll(now)

    def _live_pulses(self, now: float) -> Optional[HwServo]:
        """The last HwServo if it is engaged and fresh (else the Sabertooth's R/C timeout has stopped the motors)."""
        s = self._servo
        return s if s is not None and s.engaged and now - self._servo_rx_s <= self.p['pulse_timeout_s'] else None

    @staticmethod
    def _off_neutral(s: HwServo) -> bool:
        return abs(s.main_pulse_us - NEUTRAL_US) > NEUTRAL_TOLERANCE_US

    def _apply_pulses(self, now: float) -> None:
        s = self._live_pulses(now)
        if s is not None:
            if self._winch_held and self._off_neutral(s):
                self._winch_held = False
                self.plant.lock_winch(False)
                self.get_logger().info(f'winch unlocked, flight released at t = {self.plant.t:.2f} s: first '
                                       f'drive pulse {s.main_pulse_us:.1f} us')
            self.plant.set_pulses(s.main_pulse_us, s.storage_pulse_us)
        else:
            self.plant.set_pulses(None, None)  # the Sabertooth's R/C timeout stops the motors

    def _driven(self, now: float) -> bool:
        s = self._live_pulses(now)
        return s is not None and self._off_neutral(s)

    def _report_position(self) -> None:
        """A zero-change event with the drum's position (position_reports.py says when and why)."""
        enc = self.plant.encoder
        if enc.dropout:
            return
        self.pub_encoder.publish(position_msg(self._header(), enc.reported, self._reports.period_s,
                                              self.plant.t))   # the (held) device time

    def _header(self) -> Header:
        return Header(stamp=self.get_clock().now().to_msg(), frame_id='winch')

    def _publish_encoder(self) -> bool:
        events = self.plant.encoder_events()
        if not events:
            return False
        header = self._header()
        for ev in events:
            self.pub_encoder.publish(encoder_msg(header, ev))
        self._counts['encoder'] += len(events)
        return True

    def _on_analog(self) -> None:
        if self.plant is None:
            return
        t0 = time.monotonic()
        a = self.plant.analog()
        # analog_detach: the InterfaceKit is off the USB (read anyway: the noise sequence stays undisturbed)
        if not getattr(self.plant, 'analog_attached', True):
            self._counts['analog_withheld'] += 1
            return
        self.pub_analog.publish(analog_msg(self._header(), a))
        self._counts['analog'] += 1
        self._worked('analog', t0)

    def _on_truth(self) -> None:
        if self.plant is None:
            return
        t0 = time.monotonic()
        truth = self.plant.truth()
        msg = fill_truth(SimTruth(header=self._header()), truth)
        set_received_pulses(msg, self._servo, time.monotonic() - self._servo_rx_s)   # as this node got them
        if not hasattr(truth, 'active_faults'):
            msg.active_faults = self._faults
        self.pub_truth.publish(msg)
        self._counts['truth'] += 1
        self._worked('truth', t0)

    def _on_servo(self, msg: HwServo) -> None:
        try:
            if msg.engaged:
                check_pulse('main', msg.main_pulse_us)
                check_pulse('storage', msg.storage_pulse_us)
        except ValueError as exc:  # ignored: the last good pulses age out through pulse_timeout_s
            self._counts['servo_refused'] += 1
            self.get_logger().error(f'/hw/servo refused: {exc}', throttle_duration_sec=1.0)
            return
        self._servo, self._servo_rx_s = msg, time.monotonic()
        self._counts['servo'] += 1

    # ---- services --------------------------------------------------------------------------
    def _active_faults(self) -> int:
        return int(getattr(self.plant.truth(), 'active_faults', self._faults)) if self.plant else 0

    def _on_fault(self, req: SimFault.Request, res: SimFault.Response) -> SimFault.Response:
        if fault_service.answer(self.plant, self.load_error, req, res):
            self._faults = (self._faults | req.fault) if req.active else (self._faults & ~req.fault)
            self.get_logger().warning(f'fault {res.message}')
            self.diagnostics.publish_now()
        res.active_faults = self._active_faults()
        return res

    def _on_reset(self, req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        error = self._restart_plant()
        self._counts['resets'] += not error
        res.success = not error
        res.message = error or (f"scenario {self.p['scenario']!r} restarted at t = 0"
                                + (' airborne' if self.p['start_airborne'] else ''))
        self.get_logger().info(f'reset: {res.message}')
        return res

    # ---- diagnostics -----------------------------------------------------------------------
    def _report(self):
        values = dict(self.schedule.summary())
        values.update({f'{k}_callback_max_ms': round(v * 1e3, 2) for k, v in self._work_max_s.items()})
        values.update({'encoder_events_published': self._counts['encoder'],
                       'analog_published': self._counts['analog'],
                       'analog_withheld': self._counts['analog_withheld'], 'truth_published': self._counts['truth'],
                       'servo_received': self._counts['servo'], 'servo_refused': self._counts['servo_refused'],
                       'resets': self._counts['resets'], 'winch_held': self._winch_held})
        values['scenario'] = self.p['scenario']
        values.update(autopilot_link.diagnostic_values(self.emulator))
        if self.plant is None:
            return ERROR, f'no plant running: {self.load_error}', values
        truth = self.plant.truth()
        wall = time.monotonic() - self._start_s
        behind = wall - (self.plant.t - self._sim_t0)
        values.update({'sim_time_s': round(self.plant.t, 3), 'sim_behind_wall_s': round(behind, 3),
                       'scheduling': self.scheduling, 'events': int(getattr(truth, 'events', 0)),
                       'active_faults': self._active_faults(),
                       'pulse_age_s': round(time.monotonic() - self._servo_rx_s, 3) if self._servo else 'never'})
        frac = self.schedule.on_schedule_fraction
        if frac < 0.999:
            return WARN, f'behind schedule: {frac:.2%} of steps on time', values
        return OK, f'real time: {frac:.2%} of steps on time', values

    def before_exit(self) -> None:
        # stderr: the benchmark reads these lines from the node's output
        print('[sim] step schedule: ' + ', '.join(f'{k}={v}' for k, v in self.schedule.summary().items()),
              file=sys.stderr, flush=True)
        print('[sim] longest callbacks: ' + ', '.join(f'{k}={v * 1e3:.2f} ms' for k, v in self._work_max_s.items()),
              file=sys.stderr, flush=True)
        self.emulator.transport.close()


def main(args=None) -> int:
    """Spun by rclpy's events executor, cheaper and steadier under load (docs/perf/sim_node.md);
    start-up objects are frozen out of the collector's way (shorter pauses while stepping)."""
    return run_node(SimNode, args, executor=EventsExecutor, after_start=gc.freeze)


if __name__ == '__main__':
    raise SystemExit(main())
