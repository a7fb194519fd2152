"""`ros2 launch kite_control field.launch.py [record:=DIR]`: the field profile (see profile_launch.py)."""
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
from profile_launch import profile_launch  # noqa: E402


def generate_launch_description():
    return profile_launch('field')
