"""Test session set-up: a ROS domain of our own, DDS kept on this machine, helpers importable."""
import os
import sys

# Each test run gets its own ROS_DOMAIN_ID (parallel runs on a shared machine must not hear each
# other); a caller may fix it by setting KITE_TEST_DOMAIN_ID.
os.environ['ROS_DOMAIN_ID'] = os.environ.get('KITE_TEST_DOMAIN_ID', str(10 + os.getpid() % 90))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('PYTHONUNBUFFERED', '1')
sys.path.insert(0, os.path.dirname(__file__))
