"""State estimation of the winch: the thesis's lag filters and a Kalman filter (plain Python)."""
