"""The field day on the console (plain Python): the pre-flight checklist `kite preflight` wrote, shown before
LAUNCH and, where the profile asks for it (require_preflight: the field profile), required for LAUNCH; and the
cable-length reference (the driver's set_cable_length: set a length, or confirm a restored one).
"""
from __future__ import annotations

import json
import math
import os
import time
from typing import Any, Dict, Mapping, Optional, Tuple


def cable_args(args: Mapping[str, Any]) -> Tuple[Optional[Dict[str, Any]], Optional[str]]:
    """set_cable_length's arguments from the page: {"length_m": 30.0} or {"confirm": true}."""
    if args.get('confirm') is True:
        return {'confirm': True, 'length_m': 0.0}, None
    v = args.get('length_m')
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        return None, 'set_cable_length needs "length_m" (a number, m) or "confirm": true'
    return {'confirm': False, 'length_m': float(v)}, None


def load_report(path: str, now_s: Optional[float] = None) -> Dict[str, Any]:
    """The checklist file as the page shows it: its checks, its age and whether it could be read."""
    path = os.path.expanduser(path)
    now_s = time.time() if now_s is None else now_s
    try:
        with open(path, encoding='utf-8') as f:
            doc = json.load(f)
        age = now_s - os.path.getmtime(path)
    except FileNotFoundError:
        return {'path': path, 'found': False, 'error': 'no checklist yet: run kite preflight'}
    except (OSError, ValueError) as exc:
        return {'path': path, 'found': False, 'error': f'cannot read {path}: {exc}'}
    checks = doc.get('checks') if isinstance(doc, dict) else None
    if not isinstance(checks, list):
        return {'path': path, 'found': False, 'error': f'{path} is not a kite preflight checklist'}
    return {'path': path, 'found': True, 'age_s': round(age, 1), 'time': doc.get('time'),
            'passed': bool(doc.get('passed')), 'profile': doc.get('profile'), 'checks': checks}


def launch_block(report: Mapping[str, Any], required: bool, max_age_s: float) -> Optional[str]:
    """Why LAUNCH is refused for the checklist (None: allowed, or not required)."""
    if not required:
        return None
    if not report.get('found'):
        return f"a passed pre-flight checklist is required here (require_preflight): {report.get('error')}"
    failed = [c.get('name', '?') for c in report.get('checks', []) if c.get('status') == 'FAIL']
    if failed:
        return f"the pre-flight checklist FAILs: {', '.join(failed)}; fix them and run kite preflight again"
    if report.get('age_s', math.inf) > max_age_s:
        return (f"the pre-flight checklist is {report['age_s'] / 60:.0f} min old (more than "
                f"{max_age_s / 60:.0f}); run kite preflight again")
    return None


def cable_state(driver_values: Mapping[str, str]) -> Dict[str, Any]:
    """The cable-length reference from the driver's /diagnostics values."""
    return {'length_m': driver_values.get('cable_length_m'),
            'unverified': driver_values.get('cable_length_unverified') == 'True',
            'restored_from': driver_values.get('cable_length_restored_from', ''),
            'store': driver_values.get('cable_length_store', '')}
