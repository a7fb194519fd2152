"""AUTO's over-the-winch guard: the thesis's set-points (Figure 6.4) cannot fly every wind.

The reel-in's low pitch lets the glider glide upwind, over the winch. The thesis's own cases end their reel-ins
a little past it (Table 6.4's rows: up to 0.18 rad on the upwind side) and fly on; in a light wind the reel-in
goes on until the glider has glided down on the upwind side, and the next reel-out's pitch-up stalls it into the
ground (docs/perf/robustness.md: every AUTO crash, 16-18 m/s). So while AUTO reels in, a tether that has passed
the vertical (acos(h / L), straight-tether geometry, closer than overhead.cross_angle_rad) and then leans
overhead.upwind_angle_rad to the other side ends the reel-in early: the relay turns to reel-out, the stroke is
shorter, and the reason is on ControllerStatus (LIMIT_OVERHEAD). h / L cannot tell the two sides apart; the
passage through the vertical does, since a reel-in carries the glider upwind. AUTO's laws are unchanged;
ADAPTIVE slows its own reel-in near the vertical (adaptive.py) and is left alone.
"""
from __future__ import annotations

from typing import Optional

from kite_control.control.glider import GliderInfo
from kite_control.control.settings import OverheadSettings
from kite_control.control.spoiler import tether_angle_rad


class OverheadGuard:
    def __init__(self, settings: OverheadSettings):
        self.s = settings
        self.crossed = False    # this reel-in has brought the glider over the winch
        self._near_since: Optional[float] = None     # when the tether last came near the vertical

    def update(self, t_s: float, reeling_in: bool, glider: Optional[GliderInfo], cable_length_m: float,
               ground_altitude_m: float) -> Optional[str]:
        """Why the reel-in must end now (None: it may go on). glider: fresh telemetry with the link up, or None.
        The pass must hold overhead.debounce_s: near the vertical h / L is flat, so height noise reads as angle."""
        s = self.s
        if not reeling_in or not s.enabled:
            self.crossed, self._near_since = False, None
            return None
        if glider is None or glider.on_ground(ground_altitude_m) or cable_length_m < s.min_cable_m:
            return None
        theta = tether_angle_rad(glider, cable_length_m)
        if theta >= s.cross_angle_rad:
            self._near_since = None
        elif self._near_since is None:
            self._near_since = t_s
        self.crossed = self.crossed or (self._near_since is not None and t_s - self._near_since >= s.debounce_s)
        if not self.crossed or theta < s.upwind_angle_rad:
            return None
        return (f'glider past the winch (tether {theta:.2f} rad upwind of the vertical, '
                f'{glider.relative_altitude_m:.0f} m up on {cable_length_m:.0f} m, overhead.upwind_angle_rad '
                f'{s.upwind_angle_rad:g}): reel-in ended early')
