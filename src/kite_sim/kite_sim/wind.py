"""Wind at the glider: steady speed with a ramp, white noise on each NED axis, and gusts (thesis 6.6-6.9).

The wind blows towards South (from North, along the pendulum frame's +x). Noise: as Simulink's
band-limited white noise block the thesis used, a zero-order-held Gaussian with variance
PSD / T_s per axis (PSD the noise power in (m/s)^2/Hz, T_s the noise sample time), seeded, so the
sequence does not depend on the physics step. Gusts add speed along the wind: 1 - cos over their
duration, or a step while `hold` (a gust injected with no duration lasts until cleared).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import List, Sequence, Tuple

import numpy as np


@dataclass
class Gust:
    start_s: float
    duration_s: float        # 0 with hold=True: a step until removed
    speed_mps: float
    hold: bool = False

    def speed_at(self, t_s: float) -> float:
        dt = t_s - self.start_s
        if dt < 0.0:
            return 0.0
        if self.hold:
            return self.speed_mps
        if dt > self.duration_s:
            return 0.0
        return 0.5 * self.speed_mps * (1.0 - math.cos(2.0 * math.pi * dt / self.duration_s))


@dataclass(frozen=True)
class WindParams:
    speed_mps: float = 22.0
    noise_psd: Tuple[float, float, float] = (0.0, 0.0, 0.0)  # (m/s)^2/Hz on N, E, D
    noise_sample_s: float = 0.04
    ramp_to_mps: float = float('nan')                         # nan: no ramp
    ramp_start_s: float = 0.0
    ramp_duration_s: float = 0.0
    seed: int = 1
    gusts: Tuple[Tuple[float, float, float], ...] = ()        # (start_s, duration_s, speed_mps)


@dataclass
class Wind:
    params: WindParams
    gusts: List[Gust] = field(default_factory=list)

    def __post_init__(self):
        p = self.params
        self._sigma = tuple(math.sqrt(max(s, 0.0) / p.noise_sample_s) for s in p.noise_psd)
        self._noisy = any(s > 0.0 for s in self._sigma)
        self._rng = np.random.default_rng(p.seed)
        self._samples: List[Tuple[float, float, float]] = []
        self._inv_ts = 1.0 / p.noise_sample_s
        for g in p.gusts:
            self.gusts.append(Gust(float(g[0]), float(g[1]), float(g[2])))

    def steady_speed(self, t_s: float) -> float:
        """Mean speed with the ramp: linear from speed_mps to ramp_to_mps over the ramp's duration."""
        p = self.params
        if p.ramp_to_mps != p.ramp_to_mps or t_s <= p.ramp_start_s:
            return p.speed_mps
        if p.ramp_duration_s <= 0.0 or t_s >= p.ramp_start_s + p.ramp_duration_s:
            return p.ramp_to_mps
        return p.speed_mps + (p.ramp_to_mps - p.speed_mps) * (t_s - p.ramp_start_s) / p.ramp_duration_s

    def _noise(self, t_s: float) -> Tuple[float, float, float]:
        k = int(t_s * self._inv_ts + 1e-9)
        while k >= len(self._samples):
            batch = self._rng.standard_normal((1024, 3)) * np.asarray(self._sigma)
            self._samples.extend(tuple(float(x) for x in row) for row in batch)
        return self._samples[k]

    def ned(self, t_s: float) -> Tuple[float, float, float]:
        """Wind velocity (N, E, D) in m/s: towards South at the steady speed, plus gusts and noise."""
        u = self.steady_speed(t_s)
        for g in self.gusts:
            u += g.speed_at(t_s)
        if self._noisy:
            n = self._noise(t_s)
            return -u + n[0], n[1], n[2]
        return -u, 0.0, 0.0

    def add_gust(self, gust: Gust) -> None:
        self.gusts.append(gust)

    def remove_held(self) -> None:
        self.gusts[:] = [g for g in self.gusts if not g.hold]


def noise_sigma(psd: Sequence[float], sample_s: float) -> List[float]:
    return [math.sqrt(s / sample_s) for s in psd]
