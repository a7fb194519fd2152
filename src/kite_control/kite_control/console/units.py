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
    """'deploy_current_a' -> ('deploy current', 'A'); a name without a known suffix has unit ''."""
    base = name.rsplit('.', 1)[-1]
    for suffix, unit in _SUFFIXES:
        if base.endswith(suffix) and len(base) > len(suffix):
            return base[:-len(suffix)].replace('_', ' '), unit
    return base.replace('_', ' '), ''
