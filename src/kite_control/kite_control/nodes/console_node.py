"""The operator console node: serves the page (kite_control/console/static) and bridges it to ROS.

Thin shell: the logic lives in kite_control.console (frames, commands, params, auth, health,
server). This node subscribes to what the page shows, calls the services the page commands, reads
and sets the controller's parameters through the rcl_interfaces parameter services, and publishes
every command on /console/commands so it lands in the bag.
"""
from __future__ import annotations

import concurrent.futures
import threading
import time
from typing import Callable, Dict, List, Optional

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from std_srvs.srv import SetBool

from kite_common.diagnostics import ERROR, OK, WARN, Diagnostics
from kite_common.main import run_node
from kite_common.node_params import ParamTable
from kite_common.params import ParamSpec
from kite_common.qos import LATCHED
from kite_control.console import frames
from kite_control.console.auth import serve_refusal
from kite_control.console.commands import MODE_STOP, Command, Outcome, allowed_now, record_fields
from kite_control.console.health import HealthBook, recorder_summary
from kite_control.console.params import (
    ParamInfo,
    check_value,
    info_from_descriptor,
    parameter_msg,
    select_setpoints,
    value_from_msg,
)
from kite_control.console.server import ConsoleServer
from kite_interfaces.msg import ControllerStatus, GliderState, LinkStatus, OperatorCommand, WinchState
from kite_interfaces.srv import EStop, ReleaseCable, SetMode

# The set-points of issue 9: deploy/retrieve/storage currents, launch time, cable-length limits, pitches.
SETPOINT_PATTERN = r'^(deploy_current|retrieve_current|storage_current|launch_time|cable_min|cable_max|pitch_[a-z]+)_'
SPECS = [
    ParamSpec('port', 8080, 'TCP port of the page (0: any free port, see /diagnostics)', 0, 65535, read_only=True),
    ParamSpec('bind_address', '127.0.0.1', 'address to listen on; not loopback needs token', read_only=True),
    ParamSpec('token', '', 'secret every request must carry when bind_address is not loopback', read_only=True),
    ParamSpec('replay', False, 'show a replayed bag: all commands disabled'),
    ParamSpec('detect_replay', True, 'treat the graph as a replay when a replay/player node publishes the data'),
    ParamSpec('frame_rate_hz', 20.0, 'frames to the page per second', 10.0, 20.0, read_only=True),
    ParamSpec('command_rate_hz', 5.0, 'commands per second a page may send on average (e-stop unlimited)',
              0.5, 50.0),
    ParamSpec('controller_node', '/controller', 'node whose parameters are the set-points', read_only=True),
    ParamSpec('setpoint_pattern', SETPOINT_PATTERN,
              'regular expression selecting the set-point parameters (empty, or none matching: all writable numbers)'),
    ParamSpec('estop_service', '/winch_driver/estop', 'driver e-stop (kite_interfaces/EStop)', read_only=True),
    ParamSpec('set_mode_service', '/controller/set_mode', 'controller mode (SetMode)', read_only=True),
    ParamSpec('record_service', '/recorder/record', 'recorder start/stop (std_srvs/SetBool)', read_only=True),
    ParamSpec('release_service', '/mavlink_bridge/release_cable', 'cable release (ReleaseCable)', read_only=True),
    ParamSpec('data_stale_s', 1.0, 'age after which live data raises an alarm', 0.1, 60.0),
    ParamSpec('diag_stale_s', 3.0, 'age after which a node without diagnostics is stale', 1.0, 60.0),
    ParamSpec('battery_low_v', 21.0, 'battery alarm threshold', 0.0, 60.0),
]
REPLAY_WORDS = ('replay', 'player')


class ConsoleNode(Node):
    def __init__(self):
        super().__init__('console')
        self.p = ParamTable(self, SPECS)
        self._lock = threading.Lock()
        self.health = HealthBook(data_stale_s=self.p['data_stale_s'], diag_stale_s=self.p['diag_stale_s'],
                                 battery_low_v=self.p['battery_low_v'])
        self.winch: Optional[dict] = None
        self.glider: Optional[dict] = None
        self.controller: Optional[dict] = None
        self.winch_seq = self.glider_seq = 0
        self.recorder_values: Dict[str, str] = {}
        self.recorder_diag: Optional[dict] = None
        self.params: Dict[str, ParamInfo] = {}
        self.params_version = 0
        self.params_sent_version = -1
        self.params_frame_at = 0.0
        self.detected_replay = False
        self.recent: List[dict] = []
        self._describing = False
        self._params_missing = 0

        self.create_subscription(WinchState, '/winch/state', self._on_winch, qos_profile_sensor_data)
        self.create_subscription(GliderState, '/glider/state', self._on_glider, qos_profile_sensor_data)
        self.create_subscription(ControllerStatus, '/controller/status', self._on_status, 10)
        self.create_subscription(LinkStatus, '/glider/link', self._on_link, LATCHED)
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 50)
        self.cmd_pub = self.create_publisher(OperatorCommand, '/console/commands', 10)

        ctl = self.p['controller_node'].rstrip('/')
        self.estop_cli = self.create_client(EStop, self.p['estop_service'])
        self.mode_cli = self.create_client(SetMode, self.p['set_mode_service'])
        self.record_cli = self.create_client(SetBool, self.p['record_service'])
        self.release_cli = self.create_client(ReleaseCable, self.p['release_service'])
        self.list_cli = self.create_client(ListParameters, f'{ctl}/list_parameters')
        self.describe_cli = self.create_client(DescribeParameters, f'{ctl}/describe_parameters')
        self.get_cli = self.create_client(GetParameters, f'{ctl}/get_parameters')
        self.set_cli = self.create_client(SetParameters, f'{ctl}/set_parameters')

        self.server: Optional[ConsoleServer] = None
        self.server_error = serve_refusal(self.p['bind_address'], self.p['token'])
        if self.server_error is None:
            self.server = ConsoleServer(self, self.p['bind_address'], self.p['port'], self.p['token'],
                                        self.p['frame_rate_hz'], log=self.get_logger().info,
                                        command_rate_hz=self.p['command_rate_hz'])
            if self.server.start():
                self.get_logger().info(f'console at {self.url()}' + (' (token required)' if self.p['token'] else ''))
            else:
                self.server_error = self.server.error or 'console server did not start'
        if self.server_error:
            self.get_logger().error(self.server_error)
        self.diagnostics = Diagnostics(self, self._report)
        self.create_timer(1.0, self._graph_tick)
        self.create_timer(1.0, self._params_tick)

    # --- helpers ---------------------------------------------------------------------------
    def url(self) -> str:
        host = self.p['bind_address']
        host = f'[{host}]' if ':' in host else host
        return f'http://{host}:{self.server.port if self.server else self.p["port"]}/'

    @property
    def replay(self) -> bool:
        return bool(self.p['replay'] or self.detected_replay)

    def _report(self):
        if self.server_error:
            return ERROR, self.server_error, {'url': self.url()}
        values = {'url': self.url(), 'pages': len(self.server.clients), 'frames_sent': self.server.frames_sent,
                  'frames_skipped_slow_page': self.server.frames_skipped,
                  'refused_requests': self.server.refused_requests, 'replay': self.replay,
                  'token_required': bool(self.p['token'])}
        if self.server.error:
            return ERROR, self.server.error, values
        return (WARN if self.replay else OK), ('replay: commands disabled' if self.replay else 'serving'), values

    # --- subscriptions ---------------------------------------------------------------------
    def _on_winch(self, msg: WinchState) -> None:
        f = frames.winch_frame(msg)
        with self._lock:
            self.winch, self.winch_seq = f, self.winch_seq + 1
            self.health.note_topic('/winch/state', time.monotonic())

    def _on_glider(self, msg: GliderState) -> None:
        f = frames.glider_frame(msg)
        with self._lock:
            self.glider, self.glider_seq = f, self.glider_seq + 1
            self.health.note_topic('/glider/state', time.monotonic())

    def _on_status(self, msg: ControllerStatus) -> None:
        f = frames.controller_frame(msg)
        with self._lock:
            self.controller = f
            self.health.note_topic('/controller/status', time.monotonic())

    def _on_link(self, msg: LinkStatus) -> None:
        with self._lock:
            self.health.link = frames.link_frame(msg)

    def _on_diag(self, msg: DiagnosticArray) -> None:
        now = time.monotonic()
        with self._lock:
            for e in frames.diagnostic_entries(msg):
                self.health.note_diag(e, now)
                if e['name'].rsplit('/', 1)[-1] == 'recorder':
                    self.recorder_values, self.recorder_diag = e['values'], e

    def _graph_tick(self) -> None:
        names = self.get_node_names()
        detected = False
        if self.p['detect_replay']:
            for topic in ('/winch/state', '/controller/status', '/glider/state'):
                pubs = self.get_publishers_info_by_topic(topic)
                if any(w in i.node_name.lower() for i in pubs for w in REPLAY_WORDS):
                    detected = True
        with self._lock:
            self.health.set_graph(names)
            if detected != self.detected_replay:
                self.get_logger().warning('replay detected: commands disabled' if detected else 'replay ended')
            self.detected_replay = detected

    # --- the controller's parameters -------------------------------------------------------
    def _params_tick(self) -> None:
        if not (self.list_cli.service_is_ready() and self.describe_cli.service_is_ready()
                and self.get_cli.service_is_ready()):
            self._params_missing += 1
            # forget the set-points only when the controller is gone, not on one slow discovery round
            if self.params and self._params_missing >= 3:
                with self._lock:
                    self.params, self.params_version = {}, self.params_version + 1
            return
        self._params_missing = 0
        if self._describing:
            return
        if not self.params:
            self._describe()
        else:
            self._refresh_values()

    def _describe(self) -> None:
        self._describing = True

        def listed(fut):
            try:
                names = list(fut.result().result.names)
            except Exception:
                self._describing = False
                return
            d = self.describe_cli.call_async(DescribeParameters.Request(names=names))
            d.add_done_callback(lambda f: described(names, f))

        def described(names, fut):
            try:
                descs = list(fut.result().descriptors)
            except Exception:
                self._describing = False
                return
            g = self.get_cli.call_async(GetParameters.Request(names=names))
            g.add_done_callback(lambda f: got(descs, f))

        def got(descs, fut):
            try:
                values = [value_from_msg(v) for v in fut.result().values]
                infos = [info_from_descriptor(d, v) for d, v in zip(descs, values, strict=False)]
                chosen = select_setpoints(infos, self.p['setpoint_pattern'])
                with self._lock:
                    self.params = {i.name: i for i in chosen}
                    self.params_version += 1
                names = ', '.join(self.params) or 'none matched'
                self.get_logger().info(f'set-points from {self.p["controller_node"]}: {names}')
            finally:
                self._describing = False

        self.list_cli.call_async(ListParameters.Request()).add_done_callback(listed)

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
                    self.params_version += 1
        self.get_cli.call_async(GetParameters.Request(names=names)).add_done_callback(got)

    # --- backend for the server (called from the server thread) ----------------------------
    def _flags(self) -> dict:
        estop_live = self.estop_cli.service_is_ready()
        return {'replay': self.replay, 'commands_enabled': not self.replay, 'estop_live': estop_live,
                'estop_enabled': (not self.replay) or estop_live}

    def _params_json(self) -> List[dict]:
        return [i.to_json() for i in self.params.values()]

    def hello(self) -> dict:
        with self._lock:
            return {'type': 'hello', 'node': self.get_fully_qualified_name(),
                    'controller_node': self.p['controller_node'], 'params': self._params_json(),
                    'params_version': self.params_version, 'recent': list(self.recent), **self._flags()}

    def frame(self) -> dict:
        now = time.monotonic()
        flags = self._flags()
        with self._lock:
            f = {'type': 'frame', 't': time.time(), 'winch': self.winch, 'winch_seq': self.winch_seq,
                 'glider': self.glider, 'glider_seq': self.glider_seq, 'controller': self.controller,
                 'link': self.health.link, 'recorder': self._recorder(),
                 'health': self.health.report(now, self.replay, self.winch, self.controller),
                 'ages': {t: (None if a is None else round(a, 2)) for t in
                          ('/winch/state', '/glider/state', '/controller/status')
                          for a in [self.health.age(t, now)]},
                 'params_version': self.params_version, **flags}
            if self.params_version != self.params_sent_version or now - self.params_frame_at > 1.0:
                f['params'] = self._params_json()
                self.params_sent_version, self.params_frame_at = self.params_version, now
            return f

    def _recorder(self) -> dict:
        d = self.recorder_diag or {}
        return {**recorder_summary(self.recorder_values, d.get('message', '')), 'level': d.get('level'),
                'message': d.get('message', ''), 'up': 'recorder' in self.health.graph or (
                    self.replay and bool(d)), 'service': self.record_cli.service_is_ready()}

    def refused(self, cmd: Optional[Command], origin: str, reason: str) -> None:
        if cmd is None:
            self.get_logger().warning(f'refused a message from {origin}: {reason}')
            return
        self._log_command(cmd, origin, Outcome(False, reason))

    def submit(self, cmd: Command, origin: str) -> concurrent.futures.Future:
        out: concurrent.futures.Future = concurrent.futures.Future()

        def finish(outcome: Outcome) -> None:
            self._log_command(cmd, origin, outcome)
            if not out.done():
                out.set_result(outcome)

        why_not = allowed_now(cmd, self.replay, self.estop_cli.service_is_ready())
        if why_not:
            finish(Outcome(False, why_not))
            return out
        handler = getattr(self, f'_do_{cmd.cmd}')
        try:
            handler(cmd, origin, finish)
        except Exception as exc:
            finish(Outcome(False, f'{cmd.cmd} failed: {exc!r}'))
        return out

    def _log_command(self, cmd: Command, origin: str, outcome: Outcome) -> None:
        fields = record_fields(cmd, origin, outcome)
        msg = OperatorCommand(**fields)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.cmd_pub.publish(msg)
        entry = {'t': time.time(), **fields}
        with self._lock:
            self.recent = (self.recent + [entry])[-20:]
        text = (f"command {cmd.cmd} {fields['arguments']} from {origin}: "
                f"{'accepted' if outcome.accepted else 'REFUSED'}: {outcome.message}")
        if outcome.accepted:   # rclpy fixes a severity per call site: one call per level
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)

    @staticmethod
    def _call(client, request, on_result: Callable, on_missing: Callable[[], None]) -> None:
        if not client.service_is_ready():
            on_missing()
            return

        def done(fut):
            try:
                on_result(fut.result())
            except Exception as exc:
                on_result(exc)
        client.call_async(request).add_done_callback(done)

    def _do_estop(self, cmd: Command, origin: str, finish) -> None:
        parts: Dict[str, Optional[str]] = {'driver': None, 'controller': None}
        ok: Dict[str, bool] = {}
        lock = threading.Lock()

        def part(name: str, accepted: bool, text: str) -> None:
            with lock:
                parts[name], ok[name] = text, accepted
                if all(v is not None for v in parts.values()):
                    message = f"driver: {parts['driver']}; controller: {parts['controller']}"
                    finish(Outcome(any(ok.values()), message, {'driver_ok': ok['driver']}))

        def driver(r):
            if isinstance(r, Exception):
                part('driver', False, f'failed: {r!r}')
            else:
                part('driver', bool(r.success), f'{r.message} (faults 0x{r.fault_flags:x})')

        def controller(r):
            if isinstance(r, Exception):
                part('controller', False, f'failed: {r!r}')
            else:
                part('controller', bool(r.accepted), r.reason or ('STOP' if r.accepted else 'refused'))

        self._call(self.estop_cli, EStop.Request(rearm=False, origin=origin), driver,
                   lambda: part('driver', False, f"{self.p['estop_service']} not available"))
        self._call(self.mode_cli, SetMode.Request(mode=MODE_STOP, origin=origin), controller,
                   lambda: part('controller', False, f"{self.p['set_mode_service']} not available"))

    def _simple(self, client, request, service: str, finish, read: Callable) -> None:
        def result(r):
            finish(Outcome(False, f'failed: {r!r}') if isinstance(r, Exception) else read(r))
        self._call(client, request, result, lambda: finish(Outcome(False, f'{service} not available')))

    def _do_rearm(self, cmd, origin, finish) -> None:
        self._simple(self.estop_cli, EStop.Request(rearm=True, origin=origin), self.p['estop_service'], finish,
                     lambda r: Outcome(bool(r.success), r.message))

    def _do_set_mode(self, cmd, origin, finish) -> None:
        self._simple(self.mode_cli, SetMode.Request(mode=cmd.args['mode'], origin=origin),
                     self.p['set_mode_service'], finish,
                     lambda r: Outcome(bool(r.accepted), r.reason, {'mode': int(r.mode)}))

    def _do_record(self, cmd, origin, finish) -> None:
        self._simple(self.record_cli, SetBool.Request(data=cmd.args['on']), self.p['record_service'], finish,
                     lambda r: Outcome(bool(r.success), r.message))

    def _do_release_cable(self, cmd, origin, finish) -> None:
        self._simple(self.release_cli, ReleaseCable.Request(servo=0, pulse_us=0, origin=origin),
                     self.p['release_service'], finish, lambda r: Outcome(bool(r.success), r.message))

    def _do_set_param(self, cmd, origin, finish) -> None:
        with self._lock:
            info = self.params.get(cmd.args['name'])
        if info is None:
            finish(Outcome(False, f"{self.p['controller_node']} has no set-point '{cmd.args['name']}'"))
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
                    self.params_version += 1
                return Outcome(True, f'{info.name} = {value:g} {info.unit}'.strip(), {'value': value})
            return Outcome(False, res.reason or f'{self.p["controller_node"]} refused {info.name} = {value:g}')
        self._simple(self.set_cli, SetParameters.Request(parameters=[parameter_msg(info, value)]),
                     f"{self.p['controller_node']}/set_parameters", finish, result)

    def before_exit(self) -> None:
        if self.server:
            self.server.stop()


def main(args=None) -> int:
    return run_node(ConsoleNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
