"""What the Phidgets would publish, as kite_interfaces messages: HwEncoder events and HwAnalog readings."""
from kite_interfaces.msg import HwAnalog, HwEncoder


def encoder_msg(header, ev) -> HwEncoder:
    """One kite_sim.sensors.EncoderEvent."""
    return HwEncoder(header=header, position=int(ev.position), position_change=int(ev.position_change),
                     time_change_ms=float(ev.time_change_ms), event_time_s=float(ev.event_time_s))


def position_msg(header, position: int, period_s: float, device_time_s: float) -> HwEncoder:
    """A zero-change event: the 1047 reporting where the drum is (on attach), sent every period_s."""
    return HwEncoder(header=header, position=int(position), position_change=0,
                     time_change_ms=float(period_s * 1000.0), event_time_s=float(device_time_s))


def analog_msg(header, reading) -> HwAnalog:
    """One kite_sim.sensors.AnalogReading."""
    return HwAnalog(header=header, main_current_ratio=float(reading.main_current_ratio),
                    storage_current_ratio=float(reading.storage_current_ratio),
                    battery_sensor_v=float(reading.battery_sensor_v))
