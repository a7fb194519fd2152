# State of the MAVLink link to the autopilot (bridge, latched: transient local).
std_msgs/Header header
bool connected                        # autopilot heartbeat seen within heartbeat_timeout_s
float64 last_heartbeat_age_s          # s since the last autopilot HEARTBEAT (inf if never)
uint64 messages_received              # valid MAVLink messages decoded
uint64 bad_crc                        # frames dropped for a bad checksum
uint64 bad_frames                     # unparseable or truncated frames and stray bytes
uint64 unknown_ids                    # messages with an id this bridge does not know
string fcu_url                        # the pymavlink connection string in use
