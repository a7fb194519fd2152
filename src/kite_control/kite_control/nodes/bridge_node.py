"""The mavlink_bridge node: the glider's MP2028 autopilot on MAVLink 2 <-> the ROS graph.

Thin shell over kite_control.mavlink.bridge.Bridge, whose own I/O thread reads the link and publishes
telemetry as it is decoded; the executor (multi-threaded, so a release waiting for its ack blocks
nothing else) only carries set-points, winch state, the release service and the 1 Hz reports.
Frames from anyone but the autopilot (target_system/target_component), and unsigned ones when a
signing_key_file is set, are dropped and counted on /diagnostics (a WARN while they keep coming).
"""
from __future__ import annotations

import math

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Imu, NavSatFix, NavSatStatus
from std_msgs.msg import Header

from kite_common.diagnostics import ERROR, OK, WARN, Diagnostics
from kite_common.main import run_node
from kite_common.node_params import ParamTable
from kite_common.params import ParamSpec
from kite_common.qos import LATCHED, STREAM
from kite_control.mavlink.bridge import Bridge, BridgeSettings
from kite_control.mavlink.release import NO_ACK, ReleaseResult
from kite_control.mavlink.winch_status import WinchSnapshot
from kite_interfaces.msg import GliderState, LinkStatus, PitchSetpoint, WinchState
from kite_interfaces.srv import ReleaseCable

PARAMS = [
    ParamSpec('fcu_url', 'udpin:127.0.0.1:14550', 'pymavlink connection: udpin:/udpout:/tcp:HOST:PORT or a serial '
              'device such as /dev/ttyUSB0 (with fcu_baud); udpin listens on this machine only unless another '
              'address is given', read_only=True),
    ParamSpec('fcu_baud', 57600, 'serial baud rate, bit/s (serial fcu_url only)', 9600, 921600, read_only=True),
    ParamSpec('system_id', 255, 'MAVLink system id of this bridge (a ground station)', 1, 255, read_only=True),
    ParamSpec('component_id', 190, 'MAVLink component id of this bridge (190: MISSIONPLANNER)', 1, 255,
              read_only=True),
    ParamSpec('target_system', 1, 'MAVLink system id of the autopilot', 1, 255, read_only=True),
    ParamSpec('target_component', 1, 'MAVLink component id of the autopilot', 1, 255, read_only=True),
    ParamSpec('heartbeat_timeout_s', 3.0, 'link lost when no autopilot HEARTBEAT for this long, s', 0.5, 30.0),
    ParamSpec('setpoint_rate_hz', 10.0, 'SET_ATTITUDE_TARGET stream rate while the controller sends, Hz',
              5.0, 50.0, read_only=True),
    ParamSpec('setpoint_stale_s', 1.0, 'stop the stream when no /glider/pitch_setpoint for this long, s',
              0.2, 5.0, read_only=True),
    ParamSpec('spoiler_actuator', 1, 'MAV_CMD_DO_SET_ACTUATOR index (1-6) the glider\'s spoiler is on', 1, 6,
              read_only=True),
    ParamSpec('winch_status_rate_hz', 2.0, 'WINCH_STATUS rate to the ground station, Hz', 0.2, 10.0,
              read_only=True),
    ParamSpec('release_servo', 9, 'autopilot servo output wired to the cable release', 1, 255),
    ParamSpec('release_pulse_us', 1900, 'pulse that opens the release, us', 500, 2500),
    ParamSpec('release_timeout_s', 0.5, 'wait for COMMAND_ACK per attempt, s', 0.05, 10.0),
    ParamSpec('release_retries', 2, 'commands re-sent after an unanswered one', 0, 10),
    ParamSpec('max_publish_rate_hz', 100.0, 'cap per message type on ROS outputs under a flood, Hz', 5.0, 1000.0,
              read_only=True),
    ParamSpec('reconnect_interval_s', 1.0, 're-open the link this often after a loss, s', 0.1, 30.0,
              read_only=True),
    ParamSpec('signing_key_file', '', 'MAVLink 2 signing key file (64 hex digits, or a passphrase whose SHA-256 '
              'is the key); set: every frame sent is signed and unsigned frames are refused', read_only=True),
    ParamSpec('signing_link_id', 0, 'link id in the signatures this bridge sends', 0, 255, read_only=True),
]

IMU_FRAME, FIX_FRAME = 'glider', 'glider_gps'


class BridgeNode(Node):
    def __init__(self):
        super().__init__('mavlink_bridge')
        self.params = ParamTable(self, PARAMS, self._on_params)
        p = self.params
        self.pub_imu = self.create_publisher(Imu, '/glider/imu', STREAM)
        self.pub_fix = self.create_publisher(NavSatFix, '/glider/fix', STREAM)
        self.pub_state = self.create_publisher(GliderState, '/glider/state', STREAM)
        self.pub_link = self.create_publisher(LinkStatus, '/glider/link', LATCHED)
        settings = BridgeSettings(
            fcu_url=p['fcu_url'], fcu_baud=p['fcu_baud'], system_id=p['system_id'], component_id=p['component_id'],
            target_system=p['target_system'], target_component=p['target_component'],
            heartbeat_timeout_s=p['heartbeat_timeout_s'], setpoint_rate_hz=p['setpoint_rate_hz'],
            setpoint_stale_s=p['setpoint_stale_s'], spoiler_actuator=p['spoiler_actuator'],
            winch_status_rate_hz=p['winch_status_rate_hz'],
            max_publish_rate_hz=p['max_publish_rate_hz'], reconnect_interval_s=p['reconnect_interval_s'],
            signing_key_file=p['signing_key_file'], signing_link_id=p['signing_link_id'])
        self.bridge = Bridge(settings, self._publish, self._report_error)
        self._refused_seen = 0
        if self.bridge.conn.config_error:  # the node stays up, without a link, and says why
            self.get_logger().error(f'no MAVLink connection: {self.bridge.conn.config_error}')
        for warning in (self.bridge.signing_warning, self.bridge.status()['exposure']):
            if warning:
                self.get_logger().warning(warning)
        # best effort: matches reliable and best-effort publishers alike; only the latest value matters
        self.create_subscription(PitchSetpoint, '/glider/pitch_setpoint', self._on_pitch, qos_profile_sensor_data)
        self.create_subscription(WinchState, '/winch/state', self._on_winch, qos_profile_sensor_data)
        self.create_service(ReleaseCable, '/mavlink_bridge/release_cable', self._on_release,
                            callback_group=MutuallyExclusiveCallbackGroup())
        self.diagnostics = Diagnostics(self, self._diag_report, hardware_id=settings.fcu_url)
        self.create_timer(1.0, self._publish_link)
        self._publish_link()
        self.bridge.start()
        self.get_logger().info(f'mavlink_bridge on {settings.fcu_url} as {settings.system_id}/'
                               f'{settings.component_id}, autopilot {settings.target_system}/'
                               f'{settings.target_component}, signing {"on" if self.bridge.signature else "off"}')

    # --- from the I/O thread
    def _publish(self, names: set) -> None:
        now = self.get_clock().now().to_msg()
        g = self.bridge.ctx.glider
        with self.bridge.ctx.lock:
            if 'imu' in names and g.imu is not None:
                self.pub_imu.publish(self._imu_msg(now, g.imu))
            if 'fix' in names and g.fix is not None:
                self.pub_fix.publish(self._fix_msg(now, g.fix))
            state = self._state_msg(now, g) if names & {'state', 'link'} else None
        if state is not None:
            self.pub_state.publish(state)
        if 'link' in names:
            self._publish_link()
            self.diagnostics.publish_now()
            if not self.bridge.ctx.link.connected:
                self.get_logger().warning(f'autopilot link lost: no HEARTBEAT for '
                                          f'{self.bridge.ctx.link.timeout_s:.1f} s')
            else:
                self.get_logger().info('autopilot link up')

    def _report_error(self, text: str) -> None:
        if text:
            self.get_logger().error(text)

    @staticmethod
    def _imu_msg(stamp, imu) -> Imu:
        m = Imu(header=Header(stamp=stamp, frame_id=IMU_FRAME))
        m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w = imu.orientation
        m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = imu.angular_velocity
        m.linear_acceleration_covariance[0] = -1.0  # ATTITUDE carries no acceleration (REP-145: not provided)
        return m

    @staticmethod
    def _fix_msg(stamp, fix) -> NavSatFix:
        m = NavSatFix(header=Header(stamp=stamp, frame_id=FIX_FRAME))
        m.status.status, m.status.service = NavSatStatus.STATUS_FIX, NavSatStatus.SERVICE_GPS
        m.latitude, m.longitude, m.altitude = fix.latitude_deg, fix.longitude_deg, fix.altitude_m
        m.position_covariance_type = NavSatFix.COVARIANCE_TYPE_UNKNOWN
        return m

    def _state_msg(self, stamp, g) -> GliderState:
        m = GliderState(header=Header(stamp=stamp, frame_id=IMU_FRAME), link_ok=self.bridge.ctx.link.connected)
        for name in ('roll_rad', 'pitch_rad', 'yaw_rad', 'roll_rate_radps', 'pitch_rate_radps', 'yaw_rate_radps',
                     'latitude_deg', 'longitude_deg', 'altitude_m', 'relative_altitude_m', 'velocity_north_mps',
                     'velocity_east_mps', 'velocity_down_mps', 'airspeed_mps', 'groundspeed_mps', 'climb_rate_mps',
                     'heading_deg', 'battery_voltage_v', 'pitch_setpoint_rad'):
            setattr(m, name, float(getattr(g, name)))
        return m

    def _publish_link(self) -> None:
        b = self.bridge
        c = b.ctx.counters
        self.pub_link.publish(LinkStatus(
            header=Header(stamp=self.get_clock().now().to_msg()), connected=b.ctx.link.connected,
            last_heartbeat_age_s=float(b.ctx.link.age(b.clock())), messages_received=c.messages_received,
            bad_crc=c.bad_crc, bad_frames=c.bad_frames, unknown_ids=c.unknown_ids, fcu_url=b.settings.fcu_url))

    # --- from the executor
    def _on_pitch(self, msg: PitchSetpoint) -> None:
        refusal = self.bridge.set_pitch(msg.pitch_rad, msg.spoiler)
        if refusal:
            self.get_logger().warning(refusal, throttle_duration_sec=2.0)

    def _on_winch(self, msg: WinchState) -> None:
        self.bridge.set_winch(WinchSnapshot(msg.cable_length_m, msg.cable_speed_mps, msg.tension_n,
                                            msg.battery_voltage_v, msg.main_current_a, msg.valid))

    def _on_release(self, req: ReleaseCable.Request, resp: ReleaseCable.Response) -> ReleaseCable.Response:
        p = self.params
        servo = req.servo or p['release_servo']
        pulse = req.pulse_us or p['release_pulse_us']
        self.get_logger().warning(f'cable release asked by {req.origin or "(unnamed)"}: servo {servo} -> {pulse} us')
        try:
            r = self.bridge.release(servo, pulse, p['release_timeout_s'], p['release_retries'])
        except Exception as exc:  # noqa: BLE001 - the caller always gets an answer
            r = ReleaseResult(False, NO_ACK, 0, f'release failed: {type(exc).__name__}: {exc}')
        resp.success, resp.mav_result, resp.attempts, resp.message = r.success, r.mav_result, r.attempts, r.message
        if r.success:
            self.get_logger().info(f'cable release: {r.message}')
        else:
            self.get_logger().error(f'cable release: {r.message}')
        return resp

    def _on_params(self, changed: dict) -> None:
        if 'heartbeat_timeout_s' in changed:
            self.bridge.ctx.link.timeout_s = changed['heartbeat_timeout_s']

    def _diag_report(self):
        st = self.bridge.status()
        if st['connection_error'] and not st['connection_open']:
            level, text = ERROR, st['connection_error']
        elif st['connected']:
            level, text = OK, 'autopilot link up'
        elif st['link_losses']:
            level, text = ERROR, f'autopilot link lost (no HEARTBEAT for {self.bridge.ctx.link.timeout_s:.1f} s)'
        else:
            level, text = WARN, 'waiting for the autopilot HEARTBEAT'
        if level == OK and (st['handler_errors'] or st['flood_windows']):
            level, text = WARN, text + '; see counters'
        refused = st['foreign_messages'] + st['unsigned_refused'] + st['bad_signature'] + st['replayed']
        if refused > self._refused_seen and level != ERROR:  # someone else is talking on the link
            level = WARN
            why = st['last_foreign'] or 'signature'
            text += f'; {refused - self._refused_seen} frames not from the autopilot refused ({why})'
        self._refused_seen = refused
        age = st['last_heartbeat_age_s']
        st['last_heartbeat_age_s'] = 'inf' if math.isinf(age) else age
        return level, text, st

    def before_exit(self) -> None:
        self.bridge.stop()


def main(args=None) -> int:
    # a multi-threaded executor: the release service waits for an ack while the link keeps being read
    return run_node(BridgeNode, args, executor=lambda: MultiThreadedExecutor(num_threads=3))


if __name__ == '__main__':
    raise SystemExit(main())
