"""Limits that only tighten while the driver is active (plain Python).

While the outputs are engaged a parameter change that loosens a trip -- a higher current limit, a lower
battery minimum, a longer timeout, a wider pulse range, a trip switched off -- is refused with the
parameter, its value and why; tightening is accepted. The constants the trips and the cable length are
computed with (the winch block, the calibration, the polarity, the storage motor model) do not change
while active at all. Loosening needs the driver inactive (lifecycle deactivate) and is then reported as
"limits differ from the profile" until the start-up values are back.
"""
from __future__ import annotations

from typing import Any, Dict, List, Mapping, Optional, Sequence

from kite_common.params import ParamSpec, check, find, specs_from_dataclass
from kite_winch_driver.safety_settings import SafetySettings

# a larger value loosens: limits, timeouts, hold times, debounce counts, pulse maxima, the overdrive window
HIGHER_LOOSENS = frozenset({
    'watchdog_timeout_s', 'main_peak_current_a', 'main_peak_readings', 'main_clamp_current_a',
    'main_continuous_current_a',
    'main_thermal_time_constant_s', 'storage_speed_limit_radps', 'storage_speed_hold_s',
    'storage_unloaded_voltage_v', 'storage_unloaded_hold_s', 'storage_speed_lag_s', 'battery_hold_s',
    'encoder_stale_s', 'encoder_stale_current_a', 'sensor_timeout_s', 'sensor_stuck_s', 'sensor_stuck_voltage_v',
    'sensor_stuck_speed_radps', 'current_ratio_max', 'battery_sensor_max_v', 'pulse_slew_us_per_s',
    'main_pulse_max_us', 'storage_pulse_max_us', 'storage_overdrive_max_us', 'storage_overdrive_max_s',
    'frame_watchdog_s', 'hardware_failsafe_s', 'jog.max_voltage_v', 'jog.max_duration_s', 'jog.still_speed_radps',
})
# a smaller value loosens: minima, pulse minima, the unloaded-drive current (0 switches that trip off)
LOWER_LOOSENS = frozenset({
    'storage_unloaded_current_a', 'battery_min_v', 'battery_rearm_margin_v', 'current_ratio_min',
    'battery_sensor_min_v', 'main_pulse_min_us', 'storage_pulse_min_us', 'storage_overdrive_min_us',
    'storage_overdrive_cooldown_s', 'jog.polarity_min_counts', 'jog.polarity_min_current_a',
})
# switching off loosens
OFF_LOOSENS = frozenset({'require_hardware_failsafe'})
# what the trips and the cable length are computed with: fixed while active
FIXED_PREFIXES = ('winch.', 'calibration.', 'polarity.')
FIXED = frozenset({'storage_resistance_ohm', 'storage_k_e_vs_per_rad'})
READ_ONLY = frozenset(s.name for s in specs_from_dataclass(SafetySettings) if s.read_only)


def kind(name: str) -> Optional[str]:
    """'higher', 'lower', 'off', 'fixed', or None for a parameter that is not a safety limit."""
    if name in HIGHER_LOOSENS:
        return 'higher'
    if name in LOWER_LOOSENS:
        return 'lower'
    if name in OFF_LOOSENS:
        return 'off'
    if name in FIXED or name.startswith(FIXED_PREFIXES):
        return 'fixed'
    return None


def _number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def loosens(name: str, old: Any, new: Any) -> Optional[str]:
    """Why old -> new loosens the trip (None: it tightens or keeps it, or the name is not a limit)."""
    k = kind(name)
    if k is None or old == new:
        return None
    if k in ('higher', 'lower') and not (_number(old) and _number(new)):
        return None   # a wrong type is refused by invalid(), not compared
    if k == 'higher' and new > old:
        return f'a larger value loosens the trip (current {old!r})'
    if k == 'lower' and new < old:
        off = ' (0 switches the trip off)' if name == 'storage_unloaded_current_a' and new == 0 else ''
        return f'a smaller value loosens the trip{off} (current {old!r})'
    if k == 'off' and old and not new:
        return 'switching it off loosens the safety (current true)'
    if k == 'fixed':
        return f'the trips and the cable length are computed with it (current {old!r})'
    return None


def invalid(changes: Mapping[str, Any], specs: Sequence[ParamSpec]) -> List[str]:
    """Why values of the wrong type or out of range are refused (named, with the allowed range)."""
    reasons = []
    for name, new in changes.items():
        spec = find(specs, name)
        why = check(spec, new) if spec is not None else None
        if why:
            reasons.append(why)
    return reasons


def refusal(changes: Mapping[str, Any], current: Mapping[str, Any], active: bool,
            specs: Sequence[ParamSpec] = ()) -> Optional[str]:
    """Why a set of parameter changes is refused (None: accepted): a bad value always, a loosening while active."""
    # checked first: a value of the wrong type cannot be compared with the current one
    bad = invalid(changes, specs)
    if bad:
        return '; '.join(bad)
    if not active:
        return None
    reasons = []
    for name, new in changes.items():
        why = loosens(name, current.get(name), new)
        if why:
            reasons.append(f'{name} = {new!r} refused while the driver is active: {why}')
    if not reasons:
        return None
    return '; '.join(reasons) + '; deactivate the driver (lifecycle deactivate) to loosen a limit'


def looser_than_profile(profile: Mapping[str, Any], current: Mapping[str, Any]) -> List[str]:
    """The limits now looser than their start-up (profile) values, as 'name value (profile x)'."""
    out = []
    for name in sorted(profile):
        if name in current and kind(name) not in (None, 'fixed') and loosens(name, profile[name], current[name]):
            out.append(f'{name} {current[name]!r} (profile {profile[name]!r})')
    return out


def safety_names() -> List[str]:
    """Every SafetySettings parameter name (for the classification test)."""
    return [s.name for s in specs_from_dataclass(SafetySettings)]


def unclassified() -> List[str]:
    """Safety parameters neither classified nor read-only (a new one must be given a kind)."""
    return [n for n in safety_names() if kind(n) is None and n not in READ_ONLY]


def profile_values(values: Mapping[str, Any]) -> Dict[str, Any]:
    """The safety limits of a full parameter table (the start-up values, kept as the profile's)."""
    names = set(safety_names())
    return {k: v for k, v in values.items() if k in names}

