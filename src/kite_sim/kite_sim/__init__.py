"""The plant that stands in for the hardware: winch, tether, glider, autopilot, wind, Phidget sensors."""
