"""A stand-in controller process: WinchCommand at 50 Hz with arm=true until killed (argv: main_v storage_v)."""
import sys

import rclpy
from rclpy.node import Node

from kite_interfaces.msg import WinchCommand


def main():
    main_v, storage_v = float(sys.argv[1]), float(sys.argv[2])
    rclpy.init()
    node = Node('test_cmd_publisher')
    pub = node.create_publisher(WinchCommand, '/winch/command', 10)
    seq = [0]

    def tick():
        seq[0] += 1
        msg = WinchCommand(main_voltage_v=main_v, storage_voltage_v=storage_v, sequence=seq[0], arm=True)
        msg.header.stamp = node.get_clock().now().to_msg()
        pub.publish(msg)
    node.create_timer(0.02, tick)
    rclpy.spin(node)


if __name__ == '__main__':
    main()
