"""Simulator of the winch, tether, glider, autopilot (MAVLink), wind and Phidget sensors: the plant that stands in for the hardware."""
