# The simulator's true state (sim -> tests, benchmarks). Frames: winch at the origin, NED.
uint32 EVENT_SLACK = 1                # tension would go negative: the tether model is invalid
uint32 EVENT_STALL = 2                # apparent wind below the aero model's 15 m/s
uint32 EVENT_CRASH = 4                # altitude <= 0 after launch
uint32 EVENT_RELEASED = 8             # cable released from the glider
uint32 EVENT_ON_GROUND = 16           # glider resting on the ground (before lift-off)

std_msgs/Header header
float64 sim_time_s                    # simulated time, s

float64 cable_length_m                # l, m
float64 cable_speed_mps               # dl/dt, m/s, + pay-out
float64 phi_rad                       # tether angle out of the wind plane, rad
float64 theta_rad                     # tether angle from vertical in the wind plane, rad
float64 tension_n                     # tether tension, N (>= 0)

geometry_msgs/Point glider_position_m # NED position of the glider relative to the winch, m
geometry_msgs/Quaternion glider_attitude # body-to-NED attitude quaternion
float64 roll_rad
float64 pitch_rad
float64 yaw_rad
float64 airspeed_mps                  # apparent wind speed at the glider, m/s
float64 alpha_rad                     # angle of attack, rad
float64 pitch_setpoint_rad            # pitch set-point the autopilot is holding, rad
float64 spoiler                       # spoiler deployed, 0 retracted - 1 full (thesis 5.3)

float64 motor_speed_radps             # main motor speed, rad/s, + pay-out
float64 main_current_a                # main drive current, A, + pay-out
float64 storage_current_a             # storage drive current, A
float64 main_voltage_v                # voltage the Sabertooth applies to the main motor, V
float64 storage_voltage_v             # voltage the Sabertooth applies to the storage motor, V
float64 battery_voltage_v             # battery terminal voltage, V

geometry_msgs/Vector3 wind_mps        # wind velocity at the glider, NED, m/s

float64 main_pulse_us                 # main drive pulse last received, us
float64 storage_pulse_us              # storage drive pulse last received, us
float64 pulse_age_s                   # s since the last pulse message arrived
bool pulses_engaged                   # the last HwServo said engaged

uint32 events                         # OR of EVENT_* active now
uint32 active_faults                  # OR of SimFault.srv FAULT_* injected now
