"""One handler per incoming MAVLink message type (MAVROS's plugin idea).

A handler is `handle(msg, ctx, now_s) -> outputs`, where ctx is the bridge's BridgeContext and outputs
the set of ROS outputs that changed ('imu', 'fix', 'state', 'link'). A new message is one module here
and one line in HANDLERS.
"""
from kite_control.mavlink.handlers import attitude, command_ack, global_position, heartbeat, sys_status, vfr_hud

HANDLERS = {
    'HEARTBEAT': heartbeat.handle,
    'ATTITUDE': attitude.handle,
    'GLOBAL_POSITION_INT': global_position.handle,
    'VFR_HUD': vfr_hud.handle,
    'SYS_STATUS': sys_status.handle,
    'COMMAND_ACK': command_ack.handle,
}
