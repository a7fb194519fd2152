"""The operator console node: serves the page (kite_control/console/static) and bridges it to ROS.

Thin shell: the logic lives in kite_control.console (frames, commands, params, setpoints, services,
live, auth, health, server). This node subscribes to what the page shows, calls the services the page commands, reads
and sets the controller's parameters through the rcl_interfaces parameter services, and publishes
every command on /console/commands so it lands in the bag.
"""
from __future__ import annotations

import concurrent.futures
import time
from typing import Optional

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
from kite_control.console import field, frames
from kite_control.console.auth import is_loopback, new_token, serve_refusal
from kite_control.console.commands import MODE_STOP, Command, Outcome, allowed_now, log_text, record_fields
from kite_control.console.confirm import CONFIRM_TTL_S
from kite_control.console.health import HealthBook
from kite_control.console.live import LiveState
from kite_control.console.server import ConsoleServer
from kite_control.console.services import EstopJoin, call, call_simple, mode_outcome, success_outcome
from kite_control.console.setpoints import ParamClients, SetpointRelay
from kite_interfaces.msg import ControllerStatus, GliderState, LinkStatus, OperatorCommand, WinchState
from kite_interfaces.srv import EStop, ReleaseCable, SetCableLength, SetMode
from kite_model.contract import MODE_LAUNCH

# the controller's set-points the page edits: drive currents, launch time, cable limits, pitches
SETPOINT_PATTERN = (r'^(launch\.(time|pitch)|reactions\.pitch_hold'
                    r'|cycle\.(deploy_current|retrieve_current|storage_current|cable_min|cable_max|pitch_[a-z]+))_')
SPECS = [
    ParamSpec('port', 8080, 'TCP port of the page (0: any free port, see /diagnostics)', 0, 65535, read_only=True),
    ParamSpec('bind_address', '127.0.0.1', 'address to listen on; not loopback needs token', read_only=True),
    ParamSpec('token', '', 'secret every request must carry when bind_address is not loopback (>= 16 characters; '
              'empty: one is generated and printed once)', read_only=True),
    ParamSpec('replay', False, 'show a replayed bag: all commands disabled'),
    ParamSpec('detect_replay', True, 'treat the graph as a replay when a replay/player node publishes the data'),
    ParamSpec('frame_rate_hz', 20.0, 'the most frames to the page per second (sent when new data comes)', 10.0, 20.0,
              read_only=True),
    ParamSpec('command_rate_hz', 5.0, 'commands per second a client (address) may send on average (e-stop unlimited)',
              0.5, 50.0),
    ParamSpec('confirm_timeout_s', CONFIRM_TTL_S, 'a dangerous command runs only when its confirmation comes back '
              'within this, s', 1.0, 30.0, read_only=True),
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
    # the field day (console/field.py)
    ParamSpec('cable_service', '/winch_driver/set_cable_length', 'cable length reference (SetCableLength)',
              read_only=True),
    ParamSpec('preflight_report', '~/.local/state/kite/preflight.json', 'the checklist kite preflight writes'),
    ParamSpec('require_preflight', False, 'LAUNCH only with a passed checklist (the field profile: true)'),
    ParamSpec('preflight_max_age_s', 1800.0, 'a checklist older than this does not count for LAUNCH', 60.0, 86400.0),
]
REPLAY_WORDS = ('replay', 'player')


class ConsoleNode(Node):
    def __init__(self):
        super().__init__('console')
        self.p = ParamTable(self, SPECS)
        self.live = LiveState(HealthBook(data_stale_s=self.p['data_stale_s'], diag_stale_s=self.p['diag_stale_s'],
                                         battery_low_v=self.p['battery_low_v']))
        self.detected_replay = False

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
        self.cable_cli = self.create_client(SetCableLength, self.p['cable_service'])
        self.setpoints = SetpointRelay(ParamClients(
            self.create_client(ListParameters, f'{ctl}/list_parameters'),
            self.create_client(DescribeParameters, f'{ctl}/describe_parameters'),
            self.create_client(GetParameters, f'{ctl}/get_parameters'),
            self.create_client(SetParameters, f'{ctl}/set_parameters')),
            self.p['controller_node'], self.p['setpoint_pattern'], self.live.lock, log=self.get_logger().info)

        self.server: Optional[ConsoleServer] = None
        # a network bind without a token gets a random one: shown once on stdout, not a parameter, never logged
        self.token = self.p['token'] or ('' if is_loopback(self.p['bind_address']) else new_token())
        self.server_error = serve_refusal(self.p['bind_address'], self.token)
        if self.server_error is None:
            self._start_server()
        if self.server_error:
            self.get_logger().error(self.server_error)
        self.diagnostics = Diagnostics(self, self._report)
        self.create_timer(1.0, self._graph_tick)
        self.create_timer(1.0, self.setpoints.tick)

    def _start_server(self) -> None:
        self.server = ConsoleServer(self, self.p['bind_address'], self.p['port'], self.token,
                                    self.p['frame_rate_hz'], log=self.get_logger().info,
                                    command_rate_hz=self.p['command_rate_hz'],
                                    confirm_ttl_s=self.p['confirm_timeout_s'])
        if self.server.start():
            self.get_logger().info(f'console at {self.url()}' + (' (token required)' if self.token else ''))
            if self.token and not self.p['token']:
                print(f'console token (generated, shown only here): {self.url()}?token={self.token}', flush=True)
        else:
            self.server_error = self.server.error or 'console server did not start'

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
                  'refused_requests': self.server.refused_requests,
                  'throttled_requests': self.server.throttled_requests,
                  'open_confirmations': len(self.server.confirms), 'replay': self.replay,
                  'token_required': bool(self.token), 'token_generated': bool(self.token and not self.p['token'])}
        if self.server.error:
            return ERROR, self.server.error, values
        return (WARN if self.replay else OK), ('replay: commands disabled' if self.replay else 'serving'), values

    # --- subscriptions ---------------------------------------------------------------------
    def _on_winch(self, msg: WinchState) -> None:
        self.live.note_winch(frames.winch_frame(msg), time.monotonic())
        self._notify_pages()

    def _on_glider(self, msg: GliderState) -> None:
        self.live.note_glider(frames.glider_frame(msg), time.monotonic())
        self._notify_pages()

    def _on_status(self, msg: ControllerStatus) -> None:
        self.live.note_controller(frames.controller_frame(msg), time.monotonic())
        self._notify_pages()

    def _notify_pages(self) -> None:
        if self.server is not None:
            self.server.notify()

    def _on_link(self, msg: LinkStatus) -> None:
        self.live.note_link(frames.link_frame(msg))

    def _on_diag(self, msg: DiagnosticArray) -> None:
        self.live.note_diag(frames.diagnostic_entries(msg), time.monotonic())

    def _graph_tick(self) -> None:
        names = self.get_node_names()
        detected = False
        if self.p['detect_replay']:
            for topic in ('/winch/state', '/controller/status', '/glider/state'):
                pubs = self.get_publishers_info_by_topic(topic)
                if any(w in i.node_name.lower() for i in pubs for w in REPLAY_WORDS):
                    detected = True
        self.live.set_graph(names)
        if detected != self.detected_replay:
            self.get_logger().warning('replay detected: commands disabled' if detected else 'replay ended')
        self.detected_replay = detected

    # --- backend for the server (called from the server thread) ----------------------------
    def _flags(self) -> dict:
        estop_live = self.estop_cli.service_is_ready()
        return {'replay': self.replay, 'commands_enabled': not self.replay, 'estop_live': estop_live,
                'estop_enabled': (not self.replay) or estop_live}

    def hello(self) -> dict:
        return self.live.hello(self.get_fully_qualified_name(), self.setpoints, self._flags())

    def frame(self) -> dict:
        now = time.monotonic()
        f = self.live.frame(now, self.setpoints, self._flags(), self.record_cli.service_is_ready())
        f['field'] = self._field()
        return f

    def _field(self) -> dict:
        """The checklist before LAUNCH and the cable-length reference (console/field.py)."""
        report = field.load_report(self.p['preflight_report'])
        with self.live.lock:
            driver = dict(self.live.health.diag.get('winch_driver', {}).get('values', {}))
        return {'preflight': report, 'require_preflight': self.p['require_preflight'],
                'launch_block': field.launch_block(report, self.p['require_preflight'], self.p['preflight_max_age_s']),
                'cable': field.cable_state(driver), 'cable_service': self.cable_cli.service_is_ready()}

    def refused(self, cmd: Optional[Command], origin: str, reason: str) -> None:
        if cmd is None:
            self.get_logger().warning(f'refused a message from {origin}: {reason}')
            return
        self._log_command(cmd, origin, Outcome(False, reason))

    def precheck(self, cmd: Command) -> Optional[str]:
        """Why cmd may not go out now (replay; LAUNCH without a passed checklist), or None."""
        why_not = allowed_now(cmd, self.replay, self.estop_cli.service_is_ready())
        if not why_not and cmd.cmd == 'set_mode' and cmd.args['mode'] == MODE_LAUNCH:
            why_not = field.launch_block(field.load_report(self.p['preflight_report']), self.p['require_preflight'],
                                         self.p['preflight_max_age_s'])
        return why_not

    def controller_mode(self) -> Optional[int]:
        """The controller's mode from its latest /controller/status (None before one arrived)."""
        with self.live.lock:
            return None if self.live.controller is None else self.live.controller.get('mode')

    def submit(self, cmd: Command, origin: str) -> concurrent.futures.Future:
        out: concurrent.futures.Future = concurrent.futures.Future()

        def finish(outcome: Outcome) -> None:
            self._log_command(cmd, origin, outcome)
            if not out.done():
                out.set_result(outcome)

        why_not = self.precheck(cmd)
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
        self.live.note_command({'t': time.time(), **fields})
        text = log_text(cmd, origin, fields, outcome)
        if outcome.accepted:   # rclpy fixes a severity per call site: one call per level
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)

    # --- one method per command (Command.cmd) ----------------------------------------------
    def _do_estop(self, cmd: Command, origin: str, finish) -> None:
        join = EstopJoin(finish)
        call(self.estop_cli, EStop.Request(rearm=False, origin=origin), join.driver,
             join.missing('driver', self.p['estop_service']))
        call(self.mode_cli, SetMode.Request(mode=MODE_STOP, origin=origin), join.controller,
             join.missing('controller', self.p['set_mode_service']))

    def _do_rearm(self, cmd, origin, finish) -> None:
        call_simple(self.estop_cli, EStop.Request(rearm=True, origin=origin), self.p['estop_service'], finish,
                    success_outcome)

    def _do_set_mode(self, cmd, origin, finish) -> None:
        call_simple(self.mode_cli, SetMode.Request(mode=cmd.args['mode'], origin=origin),
                    self.p['set_mode_service'], finish, mode_outcome)

    def _do_record(self, cmd, origin, finish) -> None:
        call_simple(self.record_cli, SetBool.Request(data=cmd.args['on']), self.p['record_service'], finish,
                    success_outcome)

    def _do_release_cable(self, cmd, origin, finish) -> None:
        call_simple(self.release_cli, ReleaseCable.Request(servo=0, pulse_us=0, origin=origin),
                    self.p['release_service'], finish, success_outcome)

    def _do_set_cable_length(self, cmd, origin, finish) -> None:
        call_simple(self.cable_cli, SetCableLength.Request(length_m=cmd.args['length_m'], confirm=cmd.args['confirm'],
                                                           origin=origin), self.p['cable_service'], finish,
                    success_outcome)

    def _do_set_param(self, cmd, origin, finish) -> None:
        self.setpoints.set_param(cmd, finish)

    def before_exit(self) -> None:
        if self.server:
            self.server.stop()


def main(args=None) -> int:
    return run_node(ConsoleNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
