"""How good an estimate is against the simulator's truth: RMS errors and the delay of the speed."""
from __future__ import annotations

from typing import Dict, Sequence

import numpy as np


def rms(a: Sequence[float]) -> float:
    a = np.asarray(a, dtype=float)
    return float(np.sqrt(np.mean(a * a))) if a.size else float('nan')


def delay_s(t: Sequence[float], truth: Sequence[float], estimate: Sequence[float], max_delay_s: float = 0.5,
            grid_s: float = 0.001) -> float:
    """Lag of estimate behind truth (+ = the estimate is late), s, from the peak of their cross-correlation.

    Both signals are resampled on a uniform grid (the samples may be irregular). For each lag the
    correlation coefficient is taken over the overlapping part only (means and norms of that part), so a
    slow, non-stationary signal (a pumping cycle) does not bias the peak; the peak is refined to a fraction
    of the grid step by a parabola through the three highest points.
    """
    t = np.asarray(t, dtype=float)
    if t.size < 4 or t[-1] - t[0] <= 2.0 * max_delay_s:
        return float('nan')
    grid = np.arange(t[0], t[-1], grid_s)
    x = np.interp(grid, t, np.asarray(truth, dtype=float))
    y = np.interp(grid, t, np.asarray(estimate, dtype=float))
    x = x - x.mean()
    y = y - y.mean()
    n = grid.size
    size = 1 << int(np.ceil(np.log2(2 * n)))
    sxy_all = np.fft.irfft(np.fft.rfft(y, size) * np.conj(np.fft.rfft(x, size)), size)  # sum y[i] x[i-L]
    max_lag = int(round(max_delay_s / grid_s))
    lags = np.arange(-max_lag, max_lag + 1)
    cx, cxx = np.concatenate([[0.0], np.cumsum(x)]), np.concatenate([[0.0], np.cumsum(x * x)])
    cy, cyy = np.concatenate([[0.0], np.cumsum(y)]), np.concatenate([[0.0], np.cumsum(y * y)])
    pos = lags >= 0
    # overlap for lag L >= 0: y[L:], x[:n-L]; for L < 0: y[:n+L], x[-L:]
    y_lo = np.where(pos, lags, 0)
    y_hi = np.where(pos, n, n + lags)
    x_lo = np.where(pos, 0, -lags)
    x_hi = np.where(pos, n - lags, n)
    m = (n - np.abs(lags)).astype(float)
    sx, sxx = cx[x_hi] - cx[x_lo], cxx[x_hi] - cxx[x_lo]
    sy, syy = cy[y_hi] - cy[y_lo], cyy[y_hi] - cyy[y_lo]
    cov = sxy_all[lags % size] - sx * sy / m
    var = (sxx - sx * sx / m) * (syy - sy * sy / m)
    if not np.all(var > 0.0):
        return float('nan')
    c = cov / np.sqrt(var)
    j = int(np.argmax(c))
    frac = 0.0
    if 0 < j < c.size - 1:
        den = c[j - 1] - 2.0 * c[j] + c[j + 1]
        if den < 0.0:
            frac = 0.5 * (c[j - 1] - c[j + 1]) / den
    return float((lags[j] + frac) * grid_s)


def estimation_errors(t: Sequence[float], true_speed: Sequence[float], est_speed: Sequence[float],
                      true_tension: Sequence[float], est_tension: Sequence[float],
                      max_delay_s: float = 0.5) -> Dict[str, float]:
    """The figures the benchmark and `kite sim` report for one run of an estimator."""
    ts, es = np.asarray(true_speed, float), np.asarray(est_speed, float)
    tt, et = np.asarray(true_tension, float), np.asarray(est_tension, float)
    return {
        'speed_rms_error_mps': rms(es - ts),
        'tension_rms_error_n': rms(et - tt),
        'speed_delay_s': delay_s(t, ts, es, max_delay_s),
    }
