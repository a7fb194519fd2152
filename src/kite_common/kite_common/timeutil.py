"""Conversions between ROS time stamps and float seconds."""
from builtin_interfaces.msg import Time


def stamp_to_s(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def s_to_stamp(t: float) -> Time:
    # round to whole nanoseconds first: 1001.9999999999999 s is 1002 s 0 ns, not 1001 s 0 ns
    sec, nanosec = divmod(int(round(t * 1e9)), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)
