"""kite_sim.plant.Truth -> kite_interfaces/SimTruth, field by field (their names match)."""
import math

from geometry_msgs.msg import Point, Quaternion, Vector3

from kite_interfaces.msg import SimTruth

_FIELDS = [(n, t) for n, t in SimTruth.get_fields_and_field_types().items() if n != 'header']


def _xyz(v):
    if hasattr(v, 'x'):
        return float(v.x), float(v.y), float(v.z)
    return float(v[0]), float(v[1]), float(v[2])


def _quaternion(v) -> Quaternion:
    if hasattr(v, 'w'):
        return Quaternion(w=float(v.w), x=float(v.x), y=float(v.y), z=float(v.z))
    w, x, y, z = (float(c) for c in v)  # the plant's arrays are scalar first, [w, x, y, z] (eq 3.13)
    return Quaternion(w=w, x=x, y=y, z=z)


def fill_truth(msg: SimTruth, truth) -> SimTruth:
    for name, kind in _FIELDS:
        value = getattr(truth, name, None)
        if value is None:
            continue
        if kind == 'geometry_msgs/Point':
            x, y, z = _xyz(value)
            setattr(msg, name, Point(x=x, y=y, z=z))
        elif kind == 'geometry_msgs/Vector3':
            x, y, z = _xyz(value)
            setattr(msg, name, Vector3(x=x, y=y, z=z))
        elif kind == 'geometry_msgs/Quaternion':
            setattr(msg, name, _quaternion(value))
        elif kind == 'double':
            setattr(msg, name, float(value))
        elif kind == 'boolean':
            setattr(msg, name, bool(value))
        else:  # the integer bit fields
            setattr(msg, name, int(value))
    return msg


def set_received_pulses(msg: SimTruth, servo, age_s: float) -> SimTruth:
    """The pulses as the node last received them (HwServo or None: none yet), aged age_s in wall time."""
    if servo is not None:
        msg.main_pulse_us, msg.storage_pulse_us, msg.pulses_engaged = (servo.main_pulse_us, servo.storage_pulse_us,
                                                                       servo.engaged)
        msg.pulse_age_s = age_s
    else:
        msg.main_pulse_us = msg.storage_pulse_us = msg.pulse_age_s = math.nan
        msg.pulses_engaged = False
    return msg
