"""State estimation of the winch: the thesis's lag filters and a Kalman filter (plain Python).

make_estimator('lag' | 'kalman', winch, **settings) is what the node and the batch runner call; the
settings are the ParamSpecs in LAG_SPECS / KALMAN_SPECS (names with units), checked against their ranges.
"""
from __future__ import annotations

from kite_common.params import check, find
from kite_control.estimation.base import Estimator, SensorSample, StateEstimate
from kite_control.estimation.kalman import KALMAN_SPECS, KalmanEstimator
from kite_control.estimation.lag_estimator import LAG_SPECS, LagEstimator
from kite_model.winch import THESIS_WINCH, WinchParams

KINDS = {'lag': (LagEstimator, LAG_SPECS), 'kalman': (KalmanEstimator, KALMAN_SPECS)}

__all__ = ['Estimator', 'SensorSample', 'StateEstimate', 'KalmanEstimator', 'LagEstimator', 'KALMAN_SPECS',
           'LAG_SPECS', 'KINDS', 'make_estimator']


def make_estimator(kind: str, winch: WinchParams = THESIS_WINCH, **settings) -> Estimator:
    """A fresh estimator of `kind`; a setting unknown or out of range raises ValueError saying which."""
    if kind not in KINDS:
        raise ValueError(f'estimator {kind!r} is not known: one of {", ".join(KINDS)}')
    cls, specs = KINDS[kind]
    clean = {}
    for name, value in settings.items():
        spec = find(specs, name)
        if spec is None:
            raise ValueError(f"estimator '{kind}' has no setting {name!r}: known are "
                             + ', '.join(s.name for s in specs))
        reason = check(spec, value)
        if reason:
            raise ValueError(f"estimator '{kind}': {reason}")
        clean[name] = float(value) if spec.kind is float else value
    return cls(winch, **clean)
