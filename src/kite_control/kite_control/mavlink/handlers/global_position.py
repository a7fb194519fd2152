"""GLOBAL_POSITION_INT -> sensor_msgs/NavSatFix and the position and velocity fields of GliderState."""
from __future__ import annotations

from kite_control.mavlink.telemetry import FixData

_UNKNOWN_HDG = 65535  # UINT16_MAX: heading not known


def handle(msg, ctx, now_s: float) -> set:
    lat, lon = msg.lat * 1e-7, msg.lon * 1e-7  # degE7 -> deg
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        ctx.rejected('GLOBAL_POSITION_INT', f'position out of range: lat {lat:.7f} lon {lon:.7f}')
        return set()
    g = ctx.glider
    g.latitude_deg, g.longitude_deg = lat, lon
    g.altitude_m, g.relative_altitude_m = msg.alt * 1e-3, msg.relative_alt * 1e-3  # mm -> m
    g.velocity_north_mps, g.velocity_east_mps, g.velocity_down_mps = msg.vx * 1e-2, msg.vy * 1e-2, msg.vz * 1e-2
    if msg.hdg != _UNKNOWN_HDG:
        g.heading_deg = msg.hdg * 1e-2
    g.fix = FixData(lat, lon, g.altitude_m, now_s)
    g.extra['gpi_time_boot_ms'] = msg.time_boot_ms
    return {'fix', 'state'}

