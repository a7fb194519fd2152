"""The persisted cable length: the last length and count, written atomically by a thread of its own so a
slow disk never delays a servo frame (plain Python). The driver saves on every phase change of the controller,
while the count changes (cable.save_period_s), on set_cable_length and when it deactivates.
"""
from __future__ import annotations

import json
import os
import threading
import time
from datetime import datetime, timezone
from typing import Any, Dict, Optional

FORMAT = 'kite_winch_driver cable length 1'


def load(path: str) -> Optional[Dict[str, Any]]:
    """The saved record, None if there is none; ValueError naming the file if it cannot be read."""
    path = os.path.expanduser(path)
    if not path or not os.path.exists(path):
        return None
    try:
        with open(path, encoding='utf-8') as f:
            rec = json.load(f)
    except (OSError, ValueError) as exc:
        raise ValueError(f'cable length file {path}: {exc}') from exc
    if not isinstance(rec, dict) or rec.get('format') != FORMAT or not isinstance(rec.get('length_m'), (int, float)):
        raise ValueError(f'cable length file {path}: not a {FORMAT!r} record')
    return rec


def record(length_m: float, count: int, reason: str, unverified: bool, geometry) -> Dict[str, Any]:
    gear_ratio, capstan_radius_m, counts_per_rev = geometry
    return {'format': FORMAT, 'length_m': float(length_m), 'count': int(count), 'reason': reason,
            'unverified': bool(unverified), 'saved_at': datetime.now(timezone.utc).isoformat(timespec='seconds'),
            'gear_ratio': gear_ratio, 'capstan_radius_m': capstan_radius_m, 'counts_per_rev': counts_per_rev}


def write_atomically(path: str, rec: Dict[str, Any]) -> None:
    path = os.path.expanduser(path)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = f'{path}.tmp{os.getpid()}'
    with open(tmp, 'w', encoding='utf-8') as f:
        json.dump(rec, f, indent=1)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


class CableStore:
    """save() hands the newest record to the writer thread; errors are kept for /diagnostics."""

    def __init__(self, path: str):
        self.path = path
        self.error = ''
        self.saved = 0
        self._pending: Optional[Dict[str, Any]] = None
        self._cond = threading.Condition()
        self._stop = False
        self._busy = False
        self._thread = threading.Thread(target=self._run, name='cable-store', daemon=True)
        self._thread.start()

    def save(self, rec: Dict[str, Any]) -> None:
        with self._cond:
            self._pending = rec
            self._cond.notify()

    def _run(self) -> None:
        while True:
            with self._cond:
                while self._pending is None and not self._stop:
                    self._cond.wait()
                if self._pending is None:
                    return
                rec, self._pending, self._busy = self._pending, None, True
            try:
                write_atomically(self.path, rec)
                self.saved += 1
                self.error = ''
            except OSError as exc:
                self.error = f'cannot save the cable length to {self.path}: {exc}'
            with self._cond:
                self._busy = False
                self._cond.notify_all()

    def flush(self, timeout_s: float = 2.0) -> bool:
        """Wait until everything saved so far is on disk."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while self._pending is not None or self._busy:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
        return True

    def close(self) -> None:
        self.flush()
        with self._cond:
            self._stop = True
            self._cond.notify()
        self._thread.join(timeout=2.0)


class CableKeeper:
    """When to save (plain policy): every reason given (a phase change, a set, deactivation), and while the count
    changes at most once per period."""

    def __init__(self, store: CableStore, period_s: float):
        self.store, self.period_s = store, period_s
        self.last_count: Optional[int] = None
        self.last_save_s = -float('inf')

    def maybe_save(self, now_s: float, reference, reason: str = '') -> bool:
        count = reference.count
        if count is None:
            return False
        if not reason and (count == self.last_count or now_s - self.last_save_s < self.period_s):
            return False
        self.store.save(record(reference.length_m(), count, reason or 'length changed', reference.unverified,
                               reference.geometry))
        self.last_count, self.last_save_s = count, now_s
        return True
