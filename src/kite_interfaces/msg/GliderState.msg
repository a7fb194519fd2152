# The glider as its autopilot reports it (bridge -> controller, console), at the telemetry rate.
std_msgs/Header header
bool link_ok                          # autopilot heartbeat seen within the timeout
float64 roll_rad                      # attitude, rad (ATTITUDE)
float64 pitch_rad
float64 yaw_rad
float64 roll_rate_radps               # body rates, rad/s
float64 pitch_rate_radps
float64 yaw_rate_radps
float64 latitude_deg                  # WGS84 position (GLOBAL_POSITION_INT)
float64 longitude_deg
float64 altitude_m                    # above mean sea level, m
float64 relative_altitude_m           # above the winch (home), m
float64 velocity_north_mps            # ground velocity, NED, m/s
float64 velocity_east_mps
float64 velocity_down_mps
float64 airspeed_mps                  # VFR_HUD airspeed, m/s
float64 groundspeed_mps
float64 climb_rate_mps                # + up, m/s
float64 heading_deg
float64 battery_voltage_v             # autopilot battery (SYS_STATUS), V
float64 pitch_setpoint_rad            # last pitch set-point streamed to the autopilot, rad
