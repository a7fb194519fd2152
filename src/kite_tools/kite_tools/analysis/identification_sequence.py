"""The winch identification test (thesis 9.2, Figure 9.3): main-drive voltage steps, each held until
the motor has settled, in both directions, with the storage drive off.

Run it on the real winch with the tether off the capstan (the thesis's no-load test) while
recording; `kite identify BAG` then fits R, K_e (steady-state regression), b (and K_t when the bag
holds a tension signal: torque regression) and J (output-error fit of the step responses).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import List, Tuple

# (hold time s, main drive voltage V): up in 6 V steps to full voltage, down, then the same
# reeling in. Holds of 3 s are > 50 mechanical time constants of the thesis's winch (J R / K_e K_t ~ 50 ms).
FIGURE_9_3: List[Tuple[float, float]] = [
    (2.0, 0.0), (3.0, 6.0), (3.0, 12.0), (3.0, 18.0), (3.0, 24.0), (3.0, 12.0), (3.0, 0.0),
    (3.0, -6.0), (3.0, -12.0), (3.0, -18.0), (3.0, -24.0), (3.0, -12.0), (3.0, 0.0),
]


@dataclass(frozen=True)
class Step:
    start_s: float
    end_s: float
    main_voltage_v: float


def steps(sequence: List[Tuple[float, float]] = FIGURE_9_3) -> List[Step]:
    out, t = [], 0.0
    for hold, volts in sequence:
        if hold <= 0 or abs(volts) > 24.0:
            raise ValueError(f'step ({hold} s, {volts} V): hold must be > 0 and |V| <= 24')
        out.append(Step(t, t + hold, volts))
        t += hold
    return out


def duration_s(sequence: List[Tuple[float, float]] = FIGURE_9_3) -> float:
    return sum(h for h, _ in sequence)


def voltage_at(t_s: float, sequence: List[Tuple[float, float]] = FIGURE_9_3) -> float:
    """Main drive voltage demanded t_s after the start (0 before and after the sequence)."""
    for s in steps(sequence):
        if s.start_s <= t_s < s.end_s:
            return s.main_voltage_v
    return 0.0


# Loaded variant: the storage drive holds these voltages in turn, one per step, as a brake or a
# pull of known force on the cable (k_s K_t,s i_s) so that K_t separates from b and J.
STORAGE_LOAD_V = (0.0, 4.0, -4.0)


def storage_voltage_at(t_s: float, sequence: List[Tuple[float, float]] = FIGURE_9_3,
                       pattern: Tuple[float, ...] = STORAGE_LOAD_V) -> float:
    for n, s in enumerate(steps(sequence)):
        if s.start_s <= t_s < s.end_s:
            return pattern[n % len(pattern)]
    return 0.0


def table(sequence: List[Tuple[float, float]] = FIGURE_9_3) -> str:
    lines = ['| start s | end s | main drive V |', '| ---: | ---: | ---: |']
    lines += [f'| {s.start_s:.1f} | {s.end_s:.1f} | {s.main_voltage_v:+.1f} |' for s in steps(sequence)]
    return '\n'.join(lines)
