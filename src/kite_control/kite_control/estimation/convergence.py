"""When a Kalman start-up has converged, measurably (plain Python).

The filter starts from one sample, loosely held (kalman_model.initial_state); in its first updates the
gain is large and a start mid-motion (the winch already turning) can swing the tension state far off
while the speed variance is already small. So `valid` waits until (a) the speed and tension standard
deviations are below their bounds and (b) the last `converge_samples` encoder updates in a row had a
normalised innovation nu^2/S at most `converge_nis` (the filter agrees with the encoder, not only with
itself), or the encoder has been silent long enough to bound the speed to zero (a winch standing still).
Once met it holds until the filter starts again (a gap, a re-initialisation).
"""
from __future__ import annotations

import math

from kite_common.params import ParamSpec

CONVERGENCE_SPECS = [
    ParamSpec('valid_tension_sigma_n', 100.0, 'estimate valid only once the tension uncertainty is below this '
              '(its steady state on the simulator: ~75 N), N', 1.0, 1e5),
    ParamSpec('converge_samples', 8, 'estimate valid only after this many encoder updates in a row within '
              'converge_nis', 1, 1000),
    ParamSpec('converge_nis', 9.0, 'normalised innovation nu^2/S an update may have and count as agreeing '
              '(9: 3 sigma)', 1.0, 1e4),
]


class Convergence:
    """The start-up test of a Kalman filter: covariance bounds plus a run of small innovations."""

    def __init__(self, speed_sigma_radps: float, tension_sigma_n: float, samples: int, nis_max: float):
        self._speed_var, self._tension_var = speed_sigma_radps ** 2, tension_sigma_n ** 2
        self._samples, self._nis_max = int(samples), float(nis_max)
        self.reset()

    def reset(self) -> None:
        self.converged = False
        self.streak = 0

    def note(self, nis: float) -> None:
        """One encoder update's normalised innovation (math.inf: a rejected or forced update)."""
        self.streak = self.streak + 1 if nis <= self._nis_max else 0

    def check(self, speed_var: float, tension_var: float, standing_still: bool) -> bool:
        """Converged now or before (until reset). Standing still, the encoder's silence is the evidence (the
        speed is zero within a count per STILL_S, so is the power, whatever the covariance says)."""
        if not self.converged:
            self.converged = standing_still or (self.streak >= self._samples and speed_var < self._speed_var
                                                and tension_var < self._tension_var
                                                and math.isfinite(speed_var + tension_var))
        return self.converged
