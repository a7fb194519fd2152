"""The hardware boundary: a lifecycle node with Phidget and sim backends, voltage-to-pulse conversion and the last line of safety."""
