"""AUTO (thesis Chapter 6, Figures 6.1 and 6.4): a relay on cable length and a pitch schedule."""
from __future__ import annotations

from kite_model.contract import PHASE_NONE, PHASE_REEL_IN, PHASE_REEL_OUT  # noqa: F401 (re-exported)


class LengthRelay:
    """Figure 6.1's relay: reel-in once the cable reaches cable_max_m, reel-out once it is back at
    cable_min_m; between the two the present phase holds (hysteresis)."""

    def __init__(self, cable_min_m: float, cable_max_m: float):
        self.cable_min_m, self.cable_max_m = cable_min_m, cable_max_m
        self.phase = PHASE_NONE

    def start(self, cable_length_m: float) -> int:
        self.phase = PHASE_REEL_IN if cable_length_m >= self.cable_max_m else PHASE_REEL_OUT
        return self.phase

    def update(self, cable_length_m: float) -> int:
        if self.phase == PHASE_REEL_OUT and cable_length_m >= self.cable_max_m:
            self.phase = PHASE_REEL_IN
        elif self.phase == PHASE_REEL_IN and cable_length_m <= self.cable_min_m:
            self.phase = PHASE_REEL_OUT
        elif self.phase == PHASE_NONE:
            self.start(cable_length_m)
        return self.phase


def pitch_schedule(phase: int, pitch_deploy_rad: float, pitch_retrieve_rad: float) -> float:
    """Figure 6.4 `Pit(u)`: 20 deg while deploying, 1 deg (or -3, -5) while retrieving."""
    return pitch_deploy_rad if phase == PHASE_REEL_OUT else pitch_retrieve_rad
