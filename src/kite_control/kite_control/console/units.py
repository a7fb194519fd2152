"""Units of a parameter or field, read from the suffix of its name (house rule: units in names)."""
from __future__ import annotations

from typing import Tuple

# Longest suffixes first so that '_mps2' wins over '_s' and '_radps' over '_s'.
_SUFFIXES = (
    ('_mps2', 'm/s²'), ('_radps', 'rad/s'), ('_mps', 'm/s'), ('_rad', 'rad'), ('_deg', '°'),
    ('_ohm', 'Ω'), ('_nm', 'N·m'), ('_pct', '%'), ('_hz', 'Hz'), ('_us', 'µs'), ('_ms', 'ms'),
    ('_kg', 'kg'), ('_a', 'A'), ('_v', 'V'), ('_s', 's'), ('_m', 'm'), ('_n', 'N'), ('_w', 'W'),
    ('_j', 'J'),
)


def split_unit(name: str) -> Tuple[str, str]:
    """'deploy_current_a' -> ('deploy current', 'A'), 'launch.time_s' -> ('time (launch)', 's'); a name without
    a known suffix has unit ''."""
    group, _, base = name.rpartition('.')
    label, unit = base.replace('_', ' '), ''
    for suffix, u in _SUFFIXES:
        if base.endswith(suffix) and len(base) > len(suffix):
            label, unit = base[:-len(suffix)].replace('_', ' '), u
            break
    return (f'{label} ({group})' if group else label), unit
