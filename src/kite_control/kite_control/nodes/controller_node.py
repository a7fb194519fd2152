"""The controller node: a thin shell around kite_control.control.phases.PhaseMachine.

In: /winch/state (WinchState), /glider/state (GliderState), /glider/link (LinkStatus, latched),
/winch/sensors (fault_flags). Out: /winch/command at control_rate_hz, /glider/pitch_setpoint and
/controller/status at 10 Hz, /diagnostics at 1 Hz. Service: /controller/set_mode. Every
ControllerSettings field is a parameter with its range, changeable at run time; start_mode
(stop|auto|adaptive) lets `kite up --mode auto` cycle with no operator (LAUNCH first if the
glider is on the ground).
"""
from __future__ import annotations

from collections import deque
from dataclasses import fields
from typing import Optional

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from kite_common.diagnostics import ERROR, OK, WARN, Diagnostics
from kite_common.main import run_node
from kite_common.node_params import ParamTable
from kite_common.params import ParamSpec
from kite_common.qos import LATCHED, STREAM
from kite_common.realtime import realtime_spec, request_realtime
from kite_control.control import phases as P
from kite_control.control import schedule as gain_schedule
from kite_control.control.control_clock import ControlClock
from kite_control.control.glider import GliderInfo
from kite_control.control.settings import ControllerSettings, param_specs
from kite_control.estimation.base import StateEstimate
from kite_interfaces.msg import (
    ControllerStatus,
    CycleStats,
    GliderState,
    LinkStatus,
    PitchSetpoint,
    WinchCommand,
    WinchSensors,
    WinchState,
)
from kite_interfaces.srv import SetMode

START_MODES = {'stop': None, 'auto': P.MODE_AUTO, 'adaptive': P.MODE_ADAPTIVE}
NODE_SPECS = [
    ParamSpec('start_mode', 'stop', 'mode to enter on its own once state and link are fresh (LAUNCH first '
              'if the glider is on the ground)', choices=tuple(START_MODES)),
    ParamSpec('start_settle_s', 3.0, 'start_mode waits until the autopilot link has been up this long, so the '
              'glider already flies at our (STOP: retrieve) pitch set-point: an airborne start at the scenario\'s '
              '20 deg porpoises on the held tether up to ~900 N, more than the winch can take at its peak current', 0.0,
              60.0),
    ParamSpec('timing_window_s', 20.0, 'the latency and control-rate figures on /diagnostics cover this last '
              'stretch of time, s', 1.0, 600.0),
    ParamSpec('status_rate_hz', 10.0, 'rate of /controller/status and /glider/pitch_setpoint, Hz', 5.0, 100.0),
    ParamSpec('gain_schedule_file', '', "a gain schedule (kite tune's schedule.yaml): its set-points at the wind "
              'estimate replace these parameters at each phase change; empty: none (docs/sweep.md)'),
    realtime_spec(20),
]
# Any reliability on the publisher side matches a best-effort subscriber.
INPUT = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
STATE_FIELDS = [f.name for f in fields(StateEstimate) if f.name != 't_s']


class ControllerNode(Node):
    def __init__(self):
        super().__init__('controller')
        self.params = ParamTable(self, param_specs() + NODE_SPECS, on_change=self._on_params)
        self.scheduling = request_realtime(self.params['realtime_priority'], all_threads=True)   # the 50 Hz deadline
        self.get_logger().info(f'scheduling: {self.scheduling}')
        self.add_on_set_parameters_callback(self._check_relations)   # runs before the table's range check
        settings = ControllerSettings().with_values({s.name: self.params[s.name] for s in param_specs()}) \
            if not self._relation_problem({}) else ControllerSettings()
        self.pm = P.PhaseMachine(settings)
        self.schedule = self._load_schedule(settings)
        self._state: Optional[StateEstimate] = None
        self._state_stamp_s: Optional[float] = None
        self._state_stamp = None         # the WinchSensors stamp the state carries (WinchCommand.source_stamp)
        self._tick_clock = ControlClock(settings.control_rate_hz)
        self._latency_s: deque = deque(maxlen=60000)   # (command time, command time - sensor stamp of its state)
        self._cmd_times: deque = deque(maxlen=60000)
        self._glider: Optional[GliderInfo] = None
        self._link: Optional[LinkStatus] = None
        self._faults = 0
        self._seq = 0
        self._last_cmd: Optional[WinchCommand] = None
        self.guard_commands = 0          # commands sent between ticks by the fast current loop
        self._started = self.params['start_mode'] == 'stop'
        self._last_refusal = ''
        self._link_since: Optional[float] = None
        self.create_subscription(WinchState, '/winch/state', self._on_state, INPUT)
        self.create_subscription(GliderState, '/glider/state', self._on_glider, INPUT)
        self.create_subscription(LinkStatus, '/glider/link', self._on_link, LATCHED)
        self.create_subscription(WinchSensors, '/winch/sensors', self._on_sensors, INPUT)
        self.cmd_pub = self.create_publisher(WinchCommand, '/winch/command', STREAM)
        self.pitch_pub = self.create_publisher(PitchSetpoint, '/glider/pitch_setpoint', STREAM)
        self.status_pub = self.create_publisher(ControllerStatus, '/controller/status', STREAM)
        self.create_service(SetMode, '/controller/set_mode', self._on_set_mode)
        self.diagnostics = Diagnostics(self, self._report)
        self._control_timer = self.create_timer(1.0 / settings.control_rate_hz, self._on_timer)
        self._status_timer = self.create_timer(1.0 / self.params['status_rate_hz'], self._publish_status)
        self.get_logger().info(f'controller up: {settings.control_rate_hz:g} Hz, start_mode '
                               f'{self.params["start_mode"]}')

    # ----- parameters ---------------------------------------------------------------------------
    def _relation_problem(self, changes: dict) -> Optional[str]:
        values = {s.name: self.params.values[s.name] for s in param_specs()}
        values.update({k: v for k, v in changes.items() if k in values})
        try:
            ControllerSettings().with_values(values)
        except (ValueError, TypeError) as exc:
            return str(exc)
        return None

    def _check_relations(self, params) -> SetParametersResult:
        changes = {p.name: (float(p.value) if isinstance(p.value, int) and not isinstance(p.value, bool)
                            and isinstance(getattr(ControllerSettings(), p.name, None), float) else p.value)
                   for p in params}
        problem = self._relation_problem(changes)
        if problem:
            self.get_logger().warning(f'refused: {problem}')
            return SetParametersResult(successful=False, reason=problem)
        return SetParametersResult(successful=True)

    def _on_params(self, changed: dict) -> None:
        old_rate = self.pm.settings.control_rate_hz
        values = {s.name: self.params.values[s.name] for s in param_specs()}
        self.pm.set_settings(ControllerSettings().with_values(values))
        if 'gain_schedule_file' in changed:
            self.schedule = self._load_schedule(self.pm.settings)
        elif self.schedule is not None:
            self.schedule.set_base(self.pm, self.pm.settings)
        if 'start_mode' in changed:
            self._started = changed['start_mode'] == 'stop'
        if self.pm.settings.control_rate_hz != old_rate:
            self._control_timer.cancel()
            self.destroy_timer(self._control_timer)
            self._tick_clock = ControlClock(self.pm.settings.control_rate_hz)
            self._control_timer = self.create_timer(1.0 / self.pm.settings.control_rate_hz, self._on_timer)
        if 'status_rate_hz' in changed:
            self._status_timer.cancel()
            self.destroy_timer(self._status_timer)
            self._status_timer = self.create_timer(1.0 / changed['status_rate_hz'], self._publish_status)
        self.get_logger().info(f'set-points changed: {changed}')

    def _load_schedule(self, base: ControllerSettings) -> Optional[gain_schedule.ScheduleFollower]:
        path = self.params['gain_schedule_file']
        if not path:
            return None
        follower = gain_schedule.ScheduleFollower(gain_schedule.load(path), base)   # a bad file stops the node
        self.get_logger().info(f'gain schedule {path}: {", ".join(follower.schedule.names)} at '
                               f'{", ".join(f"{w:g}" for w in follower.schedule.winds_mps)} m/s')
        return follower

    # ----- inputs -------------------------------------------------------------------------------
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_state(self, msg: WinchState) -> None:
        # staleness is judged on arrival time in our clock, not on the sensor stamp
        self._state = StateEstimate(t_s=self._now(), **{n: getattr(msg, n) for n in STATE_FIELDS})
        self._state_stamp_s = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self._state_stamp = msg.header.stamp
        if self._tick_clock.on_estimate(self._state.t_s):     # the estimate that completes a period: act on it now
            self._step()

    def _on_timer(self) -> None:
        if self._tick_clock.on_timer(self._now()):            # no estimates: the stale reaction still runs
            self._step()

    def _on_glider(self, msg: GliderState) -> None:
        link = msg.link_ok and (self._link is None or self._link.connected)
        self._glider = GliderInfo(t_s=self._now(), link_ok=link, relative_altitude_m=msg.relative_altitude_m,
                                  airspeed_mps=msg.airspeed_mps, pitch_rad=msg.pitch_rad)

    def _on_link(self, msg: LinkStatus) -> None:
        self._link = msg
        if self._glider is not None and not msg.connected:
            g = self._glider
            self._glider = GliderInfo(g.t_s, False, g.relative_altitude_m, g.airspeed_mps, g.pitch_rad)

    def _on_sensors(self, msg: WinchSensors) -> None:
        self._faults = msg.fault_flags
        # the fast inner current loop (limits.py guard): each raw reading past the set-point re-clamps the
        # last command at once, not at the next control tick on the (lagging) estimate
        v = self.pm.on_raw_reading(self._now(), msg.main_current_a, msg.main_applied_voltage_v)
        if v is not None and self._last_cmd is not None:
            self.guard_commands += 1
            self._publish(v, self._last_cmd.storage_voltage_v, self._last_cmd.arm, msg.header.stamp)

    # ----- control ------------------------------------------------------------------------------
    def _ctx(self) -> P.Context:
        return P.Context(self._now(), self._state, self._glider, self._faults)

    def _autostart(self, ctx: P.Context) -> None:
        mode = START_MODES[self.params['start_mode']]
        g = ctx.glider
        if g is not None and g.link_ok and ctx.t_s - g.t_s <= self.pm.settings.reactions.glider_timeout_s:
            self._link_since = ctx.t_s if self._link_since is None else self._link_since
            if ctx.t_s - self._link_since < self.params['start_settle_s']:
                return                  # the autopilot is still taking up our pitch set-point
        else:
            self._link_since = None
        ok, reason = self.pm.request_mode(mode, ctx)
        if not ok and 'on the ground' in reason:
            ok, reason = self.pm.request_mode(P.MODE_LAUNCH, ctx, after_launch=mode)
        if ok:
            self._started = True
            self.get_logger().info(f'start_mode: {reason}')
        elif reason != self._last_refusal:
            self._last_refusal = reason
            self.get_logger().info(f'start_mode waiting: {reason}')

    def _step(self) -> None:
        ctx = self._ctx()
        if not self._started:
            self._autostart(ctx)
        before = self.pm.mode
        d = self.pm.update(ctx.t_s, ctx.state, ctx.glider, ctx.driver_faults)
        if self.schedule is not None and self.schedule.update(self.pm):
            self.get_logger().info(f'gain schedule at {self.schedule.wind_mps:.1f} m/s: {self.schedule.applied}')
        if self.pm.mode != before:
            if self.pm.mode == P.MODE_FAULT:
                self.get_logger().warning(self.pm.reason)
                self.diagnostics.publish_now()
            else:
                self.get_logger().info(self.pm.reason)
        # arm: for a moment after a mode starts, and whenever the driver reports its watchdog latch or
        # not-armed hold while we are in an active mode (a hiccup in the commands must not leave the
        # drives neutral under a controller that believes it is cycling); never after an e-stop
        relatch = bool(self._faults & P.DRIVER_SELF_CLEARING) and not (self._faults & ~P.DRIVER_SELF_CLEARING) \
            and self.pm.mode not in (P.MODE_STOP, P.MODE_FAULT)
        t_cmd = self._publish(d.main_voltage_v, d.storage_voltage_v, self.pm.arm_wanted(ctx.t_s) or relatch,
                              self._state_stamp)
        self._cmd_times.append(t_cmd)
        fresh = ctx.state is not None and t_cmd - ctx.state.t_s < self.pm.settings.reactions.estimate_timeout_s
        if self._state_stamp_s and fresh:
            self._latency_s.append((t_cmd, t_cmd - self._state_stamp_s))
        # keep only the timing window: memory stays flat over an hour (the cap alone grew 9 MB in 20 min)
        since = t_cmd - self.params['timing_window_s']
        while self._cmd_times and self._cmd_times[0] < since:
            self._cmd_times.popleft()
        while self._latency_s and self._latency_s[0][0] < since:
            self._latency_s.popleft()

    def _publish(self, main_v: float, storage_v: float, arm: bool, source=None) -> float:
        self._seq += 1
        cmd = WinchCommand(main_voltage_v=float(main_v), storage_voltage_v=float(storage_v), sequence=self._seq,
                           arm=bool(arm))
        if source is not None:
            cmd.source_stamp = source
        now = self.get_clock().now()
        cmd.header.stamp = now.to_msg()
        self.cmd_pub.publish(cmd)
        self._last_cmd = cmd
        return now.nanoseconds * 1e-9

    def _on_set_mode(self, req: SetMode.Request, res: SetMode.Response) -> SetMode.Response:
        ok, reason = self.pm.request_mode(int(req.mode), self._ctx())
        if req.mode != P.MODE_STOP or ok:
            self._started = True            # an operator took over: start_mode no longer applies
        res.accepted, res.mode, res.reason = ok, self.pm.mode, reason
        text = f'set_mode {P.MODE_NAMES.get(req.mode, req.mode)} from {req.origin or "?"}: {reason}'
        if ok:
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)
        return res

    # ----- outputs ------------------------------------------------------------------------------
    def _publish_status(self) -> None:
        st = self.pm.status()
        msg = ControllerStatus()
        msg.header.stamp = self.get_clock().now().to_msg()
        for k, v in st.items():
            if k in ('last_cycle', 'cycles'):
                continue
            setattr(msg, k, type(getattr(msg, k))(v))
        msg.cycles = [_cycle(c) for c in st['cycles']]
        msg.last_cycle = _cycle(st['last_cycle']) if st['last_cycle'] else CycleStats()
        self.status_pub.publish(msg)
        pitch = PitchSetpoint(pitch_rad=float(st['pitch_setpoint_rad']), spoiler=float(st['spoiler']))
        pitch.header.stamp = msg.header.stamp
        self.pitch_pub.publish(pitch)

    def _report(self):
        st = self.pm.status()
        level = ERROR if self.pm.mode == P.MODE_FAULT else (WARN if st['limit_flags'] else OK)
        values = {'mode': st['mode_name'], 'time_in_mode_s': f'{st["time_in_mode_s"]:.1f}',
                  'limit_flags': st['limit_flags'], 'cycles': st['cycle_count'], 'sequence': self._seq}
        values['guard_commands'] = self.guard_commands
        values.update(self.timing())
        return level, f'{st["mode_name"]}: {st["last_transition_reason"]}', values

    def timing(self) -> dict:
        """Sensor-to-command latency (sensor stamp of the state used -> command) and the achieved rate."""
        out = {'scheduling': self.scheduling}
        since = (self._cmd_times[-1] if self._cmd_times else 0.0) - self.params['timing_window_s']
        lat = sorted(x for t, x in self._latency_s if t >= since)
        if lat:
            out['latency_p50_ms'] = f'{1000 * lat[len(lat) // 2]:.2f}'
            out['latency_p99_ms'] = f'{1000 * lat[min(len(lat) - 1, int(0.99 * len(lat)))]:.2f}'
            out['latency_samples'] = len(lat)
        cmds = [t for t in self._cmd_times if t >= since]
        if len(cmds) > 1 and cmds[-1] > cmds[0]:
            out['control_rate_hz'] = f'{(len(cmds) - 1) / (cmds[-1] - cmds[0]):.2f}'
        return out


def _cycle(c: dict) -> CycleStats:
    m = CycleStats()
    for k, v in c.items():
        setattr(m, k, type(getattr(m, k))(v if v not in (float('inf'), float('-inf')) else 0.0))
    return m


def main(args=None) -> int:
    return run_node(ControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
