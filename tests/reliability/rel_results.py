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
