"""The Kalman filter's fixed constants (its settings are KALMAN_SPECS in kalman.py)."""
from __future__ import annotations

import math

from kite_model.phidgets import COUNTS_PER_REV

COUNT_RAD = 2.0 * math.pi / COUNTS_PER_REV

SATURATED_SIGMA_A = 15.0       # uncertainty of a current beyond the sensor's range (up to the Sabertooth's 50 A)
MAX_SPEED_JUMP_RADPS = 400.0   # a speed step up to this (2.5 m/s of cable) is taken as real, not a glitch
COUNT_INTERVAL_S = 0.008       # the encoder's event interval (1047: 8 ms)
REINIT_AFTER_REJECTS = 5       # consecutive rejected encoder events: the count jumped, start again from it
HOLD_S = 0.03                  # no new encoder event for this long: run the filter up to the sample time
STILL_S = 0.1                  # silent this long: the shaft has not moved a count (the 1047 reports every change)
CLOCK_LEAK_S_PER_S = 1e-4      # 100 ppm drift of the device clock; small, as event-time errors become angle errors
INIT_SPEED_SIGMA_RADPS = 50.0
INIT_TENSION_SIGMA_N = 150.0
