"""The launch schedule of thesis Figure 10.3 (t from the moment LAUNCH was entered)."""
from __future__ import annotations

from typing import Tuple


def launch_voltages(t_s: float, total_time_s: float) -> Tuple[float, float]:
    """(storage_v, main_v) at time t_s of a launch lasting total_time_s (tTot).

    Figure 10.3: storage -12 V, overdriven to -24 V by a 12 V/s ramp between 0.2 and 1.2 s; the
    main drive ramps 0 -> -24 V over 1.5 s, holds, and both ramp back to zero over the last 5 s.
    """
    t, t_tot = t_s, total_time_s
    if 0.0 <= t < 1.5:
        vs = -12.0
        vm = -24.0 * t / 1.5
        if 0.2 < t < 1.2:
            vs = -12.0 - 12.0 * (t - 0.2)
    elif 1.5 <= t < t_tot - 5.0:
        vs, vm = -12.0, -24.0
    elif t_tot - 5.0 <= t < t_tot:
        vs = -12.0 + 12.0 * (t - (t_tot - 5.0)) / 5.0
        vm = -24.0 + 24.0 * (t - (t_tot - 5.0)) / 5.0
    else:
        vs, vm = 0.0, 0.0
    return vs, vm


def launch_done(t_s: float, total_time_s: float) -> bool:
    return t_s >= total_time_s
