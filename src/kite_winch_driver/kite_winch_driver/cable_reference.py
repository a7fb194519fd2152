"""The cable-length reference: which encoder count is which paid-out length (plain Python).

The 1047 counts from 0 whenever its channel opens, and the prototype's encoder may count either way; the AUTO
relay and the hard cable limits are absolute lengths (l = theta_motor / k, k = GR / CR, eq 3.23). The driver
reports `encoder_count` from this reference: sign * raw + offset, so that 0 counts is zero cable. The operator
sets the length at the present count (set_cable_length); a length restored after a driver restart (the
persisted count belongs to the first reading after the restart: the winch is assumed not to have moved) is
flagged unverified until the operator confirms it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

from kite_common.params import setting
from kite_model.phidgets import TWO_PI, cable_length_from_counts


@dataclass(frozen=True)
class CableSettings:
    """The driver's `cable.*` parameters."""
    store_path: str = setting('', 'file the last cable length and count are kept in (saved on every phase change '
                                  'and while the length changes, restored at configure); empty: not kept',
                              read_only=True)
    save_period_s: float = setting(1.0, 'while the count changes, the length is saved this often', 0.1, 60.0)
    max_length_m: float = setting(2000.0, 'set_cable_length refuses a length above this', 1.0, 100000.0)


def counts_per_m(gear_ratio: float, capstan_radius_m: float, counts_per_rev: int) -> float:
    """Encoder counts per metre of cable: k * counts_per_rev / (2 pi), k = GR / CR (eq 3.23)."""
    return gear_ratio / capstan_radius_m * counts_per_rev / TWO_PI


class CableReference:
    def __init__(self, gear_ratio: float, capstan_radius_m: float, counts_per_rev: int, reversed_: bool = False):
        self.geometry = (gear_ratio, capstan_radius_m, int(counts_per_rev))
        self.sign = -1 if reversed_ else 1
        self.offset = 0
        self.raw: Optional[int] = None
        self.pending: Optional[int] = None     # a count for the first raw reading (restore, or a set before any)
        self.unverified = False
        self.restored_from = ''                # what the restore said (file, time, reason)

    @property
    def counts_per_m(self) -> float:
        return counts_per_m(*self.geometry)

    def position(self, raw: int) -> int:
        """The reported count of a raw device position."""
        raw = int(raw)
        if self.pending is not None:
            self.offset, self.pending = self.pending - self.sign * raw, None
        self.raw = raw
        return self.sign * raw + self.offset

    @property
    def count(self) -> Optional[int]:
        """The reported count now (None before the first reading, unless a count waits for it)."""
        if self.raw is None:
            return self.pending
        return self.sign * self.raw + self.offset

    def length_m(self) -> float:
        c = self.count
        return math.nan if c is None else cable_length_from_counts(c, *self.geometry)

    def set_length(self, length_m: float) -> int:
        """length_m is paid out now: the present count becomes its count; returns it."""
        target = int(round(length_m * self.counts_per_m))
        if self.raw is None:
            self.pending = target
        else:
            self.offset = target - self.sign * self.raw
        self.unverified = False
        return target

    def restore(self, length_m: float, note: str) -> int:
        """A persisted length (after a restart): taken for the present count, unverified."""
        target = self.set_length(length_m)
        self.unverified, self.restored_from = True, note
        return target

    def confirm(self) -> None:
        self.unverified = False

    def set_reversed(self, reversed_: bool) -> None:
        """A new encoder direction: the reported count stays where it is."""
        sign = -1 if reversed_ else 1
        if sign != self.sign and self.raw is not None:
            self.offset = self.sign * self.raw + self.offset - sign * self.raw
        self.sign = sign

    def set_geometry(self, gear_ratio: float, capstan_radius_m: float, counts_per_rev: int) -> None:
        """A new winch block: the length paid out stays where it is (its count changes)."""
        if (gear_ratio, capstan_radius_m, int(counts_per_rev)) == self.geometry:
            return
        length = self.length_m()
        self.geometry = (gear_ratio, capstan_radius_m, int(counts_per_rev))
        if math.isfinite(length):
            unverified = self.unverified
            self.set_length(length)
            self.unverified = unverified
