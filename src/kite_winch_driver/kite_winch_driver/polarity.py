"""The polarity check of a jog, against the sign convention (DESIGN.md section 3: + pay-out), and the verdict
that blocks arming (plain Python).

With + volts on the main drive the current at the motor is + while it spins up (i = (V - K_e w) / R,
eq 3.24) and the capstan pays out, so the encoder must count up. The encoder and the current are judged
against each other and against the command: each mismatch has one likely cause, named with the parameter
that fixes it. A current that moves on the storage sensor instead of the main one means S1 and S2 are
swapped. What two sensors cannot tell -- both and the drive reversed at once -- the operator sees: kite
preflight asks which way the capstan turned.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

from kite_winch_driver.jog import JogRequest, JogResult
from kite_winch_driver.safety_settings import JogSettings, PolaritySettings


def _sign(x: float) -> int:
    return 1 if x > 0 else (-1 if x < 0 else 0)


def _main_verdict(v: float, enc: int, cur: float, other: float, s: JogSettings) -> Tuple[bool, str]:
    """enc, cur: the encoder travel and the main current change, each times the command's sign."""
    moved, driven = abs(enc) >= s.polarity_min_counts, abs(cur) >= s.polarity_min_current_a
    seen = f'encoder {enc:+d} counts, main current {cur:+.2f} A for {v:+.1f} V'
    if not moved and not driven:
        if abs(other) >= s.polarity_min_current_a:
            return False, (f'the storage current moved ({other:+.2f} A) when the main drive was jogged ({seen}): '
                           'S1 and S2 are swapped (servo_main_channel / servo_storage_channel, or the wires)')
        return False, (f'the main drive did not move ({seen}): is the Sabertooth powered and in R/C mode, S1 on '
                       'servo_main_channel, the battery switch on?')
    if moved and not driven:
        return False, f'the encoder moved but the main current did not ({seen}): check the main 1122 and ' \
                      'main_current_channel'
    if driven and not moved:
        return False, (f'the main current flowed but the encoder did not move ({seen}): is the capstan free (the '
                       'tether off or slack) and the encoder on encoder_channel?')
    if enc > 0 and cur > 0:
        return True, f'main drive pays out for + volts ({seen})'
    if enc < 0 < cur:
        return False, f'encoder counts down while the drive pays out: set polarity.encoder_reversed ({seen})'
    if cur < 0 < enc:
        return False, ('the main current reads negative while the drive pays out: set polarity.main_current_reversed '
                       f'(the 1122 is mounted the other way; {seen})')
    return False, ('the main drive turns the reel-in way for a pay-out command: set polarity.main_servo_reversed, '
                   f'or swap the Sabertooth M1 motor leads ({seen})')


def verdict(req: JogRequest, r: JogResult, s: JogSettings) -> Tuple[bool, str]:
    """(passed, why) of a polarity jog's result."""
    if not r.success:
        return False, f'polarity check not done: {r.message}'
    if not all(math.isfinite(x) for x in (r.main_current_mean_a, r.main_baseline_a)):
        return False, 'polarity check not done: no analog readings during the jog'
    sv = _sign(req.main_voltage_v)
    cur = (r.main_current_mean_a - r.main_baseline_a) * sv
    other = r.storage_current_mean_a - r.storage_baseline_a
    ok, why = _main_verdict(req.main_voltage_v, r.encoder_change_counts * sv, cur, other, s)
    if not ok or req.storage_voltage_v == 0.0:
        return ok, why
    st = other * _sign(req.storage_voltage_v)
    if abs(st) < s.polarity_min_current_a:
        return False, f'{why}; but the storage drive drew no current ({st:+.2f} A for {req.storage_voltage_v:+.1f} V)'
    if st < 0:
        return False, (f'{why}; but the storage current reads {st:+.2f} A for {req.storage_voltage_v:+.1f} V: set '
                       'polarity.storage_current_reversed (or polarity.storage_servo_reversed if the drum turned '
                       'the wrong way)')
    return True, f'{why}; storage current {st:+.2f} A for {req.storage_voltage_v:+.1f} V'


@dataclass
class PolarityState:
    """The last check's verdict, under the polarity settings it was judged with."""
    status: str = 'unchecked'         # unchecked | passed | failed
    why: str = 'no polarity check since the driver started'
    settings: Optional[PolaritySettings] = None

    def judged(self, passed: bool, why: str, settings: PolaritySettings) -> None:
        self.status, self.why, self.settings = ('passed' if passed else 'failed'), why, settings

    def settings_changed(self, settings: PolaritySettings) -> None:
        """New polarity parameters: the old verdict no longer applies."""
        if self.settings is not None and settings != self.settings:
            self.status, self.why, self.settings = 'unchecked', 'polarity parameters changed since the last check', None

    def blocks_arming(self) -> Optional[str]:
        if self.status == 'failed':
            return f'arming refused: polarity check failed: {self.why}; fix it and run kite preflight again'
        return None
