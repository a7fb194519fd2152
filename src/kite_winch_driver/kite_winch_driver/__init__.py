"""The hardware boundary: lifecycle driver, Phidget and sim backends, the last line of safety."""
