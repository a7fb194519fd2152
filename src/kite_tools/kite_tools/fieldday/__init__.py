"""The field day's plain-Python cores: the calibration maths and its file (calibration), the pre-flight
checks (preflight); `kite calibrate` and `kite preflight` (kite_tools.cli) wire them to the graph."""
