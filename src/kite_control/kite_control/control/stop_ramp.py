"""STOP: both drives from their last voltage to zero over 1.5 s (thesis Figure 10.12)."""
from __future__ import annotations

from typing import Tuple

RAMP_TIME_S = 1.5


def stop_voltages(t_s: float, main_old_v: float, storage_old_v: float,
                  ramp_time_s: float = RAMP_TIME_S) -> Tuple[float, float]:
    """(main_v, storage_v) t_s after STOP was entered from (main_old_v, storage_old_v).

    Figure 10.12 ramps linearly to zero in 1.5 s; after 3 s its code returns to Vold (a quirk of
    the Simulink block's timing). We hold zero instead: a stopped winch must stay stopped.
    """
    if t_s < ramp_time_s:
        f = 1.0 - t_s / ramp_time_s
        return main_old_v * f, storage_old_v * f
    return 0.0, 0.0
