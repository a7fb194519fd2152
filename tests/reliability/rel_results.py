"""Measured figures of the reliability tests, appended as JSON lines to $KITE_RELIABILITY_RESULTS (if set),
from which docs/reliability.md's tables are written."""
import json
import os
import time


def record(name: str, **figures) -> None:
    path = os.environ.get('KITE_RELIABILITY_RESULTS', '')
    if path:
        with open(path, 'a') as f:
            f.write(json.dumps(dict(case=name, date=time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime()),
                                    load_1min=os.getloadavg()[0], **figures)) + '\n')


# The reaction bounds the tests assert: (bound on an idle machine, allowance for a loaded 2-core test machine,
# where the bound comes from). The figure recorded is the measured one; the test fails beyond bound + allowance.
BOUNDS_MS = {
    'controller SIGKILL -> neutral': (150.0, 150.0, 'the driver watchdog 100 ms plus a 20 ms servo frame'),
    'link lost -> FAULT': (3500.0, 1500.0, "the bridge's 3 s heartbeat timeout plus a status period"),
    'battery sag -> neutral': (12000.0, 6000.0, 'the terminal voltage sags over seconds, then the 2 s hold'),
    'estimator SIGKILL -> FAULT': (500.0, 1000.0, "the controller's 0.5 s stale-estimate timeout"),
    'estimator SIGKILL -> neutral': (2000.0, 1500.0, 'the stale timeout, then the 1.5 s ramp to zero'),
    'mavlink_bridge SIGKILL -> FAULT': (3500.0, 1500.0, "the controller's 3 s glider timeout plus a period"),
    'simulator SIGKILL -> DEVICE_DETACHED': (600.0, 600.0, "the driver's 0.5 s sensor timeout plus a frame"),
    'link cut -> neutral': (150.0, 150.0, 'the driver watchdog 100 ms plus a 20 ms servo frame'),
    'link cut -> laptop FAULT': (600.0, 400.0, "the controller's 0.5 s stale-estimate timeout"),
}


def within(what: str, measured_ms: float) -> float:
    """Assert a measured reaction against its bound (BOUNDS_MS); returns it for the record."""
    bound, allowance, why = BOUNDS_MS[what]
    assert measured_ms <= bound + allowance, (f'{what}: {measured_ms:.0f} ms, bound {bound:.0f} ms ({why}) '
                                              f'+ {allowance:.0f} ms for load (load now {os.getloadavg()[0]:.1f})')
    return measured_ms
