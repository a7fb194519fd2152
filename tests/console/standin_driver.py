"""TEST STAND-IN for the winch driver, used by the console's end-to-end test only while the real
`winch_driver` executable is still the minimal node. It is a node named winch_driver that does the
least a driver must for the console test: /winch/command -> /hw/servo pulses (the driver area's own
conversions), /hw/encoder + /hw/analog -> /winch/sensors, and /winch_driver/estop, which drives
both channels neutral at once and latches until re-armed. No safety logic beyond that.
"""
import math
import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data

from kite_common.main import run_node
from kite_interfaces.msg import HwAnalog, HwEncoder, HwServo, WinchCommand, WinchSensors
from kite_interfaces.srv import EStop
from kite_model.phidgets import COUNTS_PER_REV
from kite_winch_driver import conversions as cv

NEUTRAL = 1500.0


class StandinDriver(Node):
    def __init__(self):
        super().__init__('winch_driver')
        self.latched = False
        self.main_v = self.storage_v = 0.0
        self.battery_v = 24.0
        self.analog = None
        self.encoder = None      # position unknown until the first encoder event
        self.events = 0
        self.servo_pub = self.create_publisher(HwServo, '/hw/servo', 10)
        self.sensors_pub = self.create_publisher(WinchSensors, '/winch/sensors', 50)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_subscription(WinchCommand, '/winch/command', self.on_command, qos_profile_sensor_data)
        self.create_subscription(HwAnalog, '/hw/analog', self.on_analog, qos_profile_sensor_data)
        self.create_subscription(HwEncoder, '/hw/encoder', self.on_encoder, qos_profile_sensor_data)
        self.create_service(EStop, '/winch_driver/estop', self.on_estop)
        self.create_timer(0.02, self.send_servo)      # the 50 Hz servo frame
        self.create_timer(1.0, self.report)

    def pulses(self):
        if self.latched:
            return NEUTRAL, NEUTRAL
        main, _ = cv.pulse_from_voltage(self.main_v, self.battery_v, 1000.0, 2000.0)
        storage, _ = cv.pulse_from_voltage(self.storage_v, self.battery_v, 1250.0, 1750.0)
        return main, storage

    def send_servo(self):
        main, storage = self.pulses()
        msg = HwServo(main_pulse_us=main, storage_pulse_us=storage, engaged=True)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.servo_pub.publish(msg)

    def on_command(self, msg):
        self.main_v, self.storage_v = msg.main_voltage_v, msg.storage_voltage_v

    def on_analog(self, msg):
        self.analog = msg
        v = cv.voltage_from_1135(msg.battery_sensor_v)
        if math.isfinite(v) and v > 1.0:
            self.battery_v = v
        if self.encoder is not None:   # a standing motor sends no encoder events: report at the sensor rate
            self.publish_sensors(self.encoder, new_event=False)

    def on_encoder(self, msg):
        self.encoder = msg
        self.publish_sensors(msg, new_event=True)

    def publish_sensors(self, msg, new_event):
        self.events += int(new_event)
        a = self.analog
        main, storage = self.pulses()
        out = WinchSensors(encoder_count=msg.position, encoder_event_time_s=msg.event_time_s,
                           encoder_events=self.events,
                           motor_angle_rad=cv.motor_angle_from_counts(msg.position, COUNTS_PER_REV),
                           main_pulse_us=main, storage_pulse_us=storage,
                           main_applied_voltage_v=cv.voltage_from_pulse(main, self.battery_v),
                           storage_applied_voltage_v=cv.voltage_from_pulse(storage, self.battery_v),
                           battery_voltage_v=self.battery_v,
                           fault_flags=WinchSensors.FAULT_ESTOP if self.latched else 0)
        if a is not None:
            out.main_current_a = cv.current_from_1122_ratio(a.main_current_ratio)
            out.storage_current_a = cv.current_from_1122_ratio(a.storage_current_ratio)
            out.main_sensor_ratio, out.storage_sensor_ratio = a.main_current_ratio, a.storage_current_ratio
            out.battery_sensor_v = a.battery_sensor_v
        out.header.stamp = self.get_clock().now().to_msg()
        self.sensors_pub.publish(out)

    def on_estop(self, req, resp):
        self.latched = not req.rearm
        if self.latched:
            self.send_servo()          # neutral at once, not at the next frame
        resp.success = True
        resp.message = 'stand-in driver: ' + ('neutral, latched' if self.latched else 're-armed')
        resp.fault_flags = WinchSensors.FAULT_ESTOP if self.latched else 0
        self.report()
        return resp

    def report(self):
        level = DiagnosticStatus.ERROR if self.latched else DiagnosticStatus.OK
        text = 'TEST STAND-IN driver: ' + ('e-stop latched' if self.latched else 'driving')
        st = DiagnosticStatus(level=level, name=self.get_fully_qualified_name(), message=text)
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(arr)


def main():
    return run_node(StandinDriver, args=sys.argv)


if __name__ == '__main__':
    raise SystemExit(main())
