"""Past the hard maximum cable length and still paying out, the glider out-pulls the brake (limits.py): it is
flown nose down until it stops pulling, in every flying mode and in FAULT."""
from __future__ import annotations

from typing import Optional, Tuple

from kite_control.control.settings import LimitSettings
from kite_control.estimation.base import StateEstimate


def overrun_pitch(state: Optional[StateEstimate], pitch: float, limits: LimitSettings,
                  mode_name: str) -> Tuple[float, Optional[str]]:
    """(the pitch set-point to send, the reason when it is the nose-down one); state: a fresh estimate or None."""
    if (state is None or state.cable_length_m < limits.cable_hard_max_m or state.cable_speed_mps <= 0.0
            or pitch <= limits.cable_overrun_pitch_rad):
        return pitch, None
    return limits.cable_overrun_pitch_rad, (f'{mode_name}: cable {state.cable_length_m:.1f} m past '
                                            f'limits.cable_hard_max_m {limits.cable_hard_max_m:g} m and paying out: '
                                            'nose down')
