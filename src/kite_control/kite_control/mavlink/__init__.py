"""MAVLink link to the glider's autopilot (plain Python, no rclpy): framing, dispatch, handlers, outputs.

The wire dialect is pymavlink's MAVLink 2 ardupilotmega (a superset of common, which holds WINCH_STATUS).
"""
from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = ['mavlink']
