"""Estimator, phase controller, MAVLink bridge, operator console, recorder and the kite command line."""
