"""Test session set-up: a ROS domain of our own, DDS kept on this machine, helpers importable."""
import fcntl
import os
import random
import signal
import sys
import tempfile

# Fast DDS derives its ports from the domain id; 1..230 are usable with the default port mapping.
_DOMAINS = range(1, 231)


def _claim_domain() -> int:
    """Each test run gets its own ROS_DOMAIN_ID: the first id whose lock file no other live run holds
    (parallel runs on a shared machine must not hear each other). The lock lasts as long as pytest."""
    ids = list(_DOMAINS)
    random.Random(os.getpid()).shuffle(ids)
    for domain in ids:
        f = open(os.path.join(tempfile.gettempdir(), f'kite-ros-domain-{domain}.lock'), 'w')
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        globals()['_domain_lock'] = f  # keep it open (and locked) for the session
        return domain
    raise RuntimeError('no free ROS domain id')


# A caller may fix the domain with KITE_TEST_DOMAIN_ID.
os.environ['ROS_DOMAIN_ID'] = os.environ.get('KITE_TEST_DOMAIN_ID') or str(_claim_domain())
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('PYTHONUNBUFFERED', '1')
sys.path.insert(0, os.path.dirname(__file__))

# Run in the background (`make test &`, nohup), pytest starts with SIGINT ignored and every program it starts
# would inherit that: the tests that stop one with SIGINT (Ctrl-C) need the default back.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)
