# The estimator's view of the winch (estimator -> controller, console), one per WinchSensors.
# Cable length grows and speed is positive when paying out. Tension is >= 0 (pulling on the glider).
std_msgs/Header header                # stamp copied from the WinchSensors it was computed from

string estimator                      # "lag" or "kalman"
float64 cable_length_m                # cable paid out beyond the reference point, m
float64 cable_speed_mps               # dl/dt, m/s, + pay-out
float64 cable_accel_mps2              # d2l/dt2, m/s^2, + pay-out
float64 motor_speed_radps             # main motor shaft speed, rad/s, + pay-out
float64 tension_n                     # tether tension at the capstan, N, >= 0

float64 main_current_a                # filtered main drive current, A, + pay-out (negative when generating)
float64 storage_current_a             # filtered storage drive current, A
float64 battery_voltage_v             # filtered battery voltage, V
float64 main_applied_voltage_v        # voltage applied to the main drive, V, + pay-out
float64 storage_applied_voltage_v     # voltage applied to the storage drive, V

float64 mech_power_w                  # T * v: mechanical power the tether delivers to the winch, W (+ when reeling out)
float64 elec_power_generated_w        # electrical power into the battery, W: -(V_applied * i_main); + when generating
float64 mech_energy_j                 # cumulative mechanical energy delivered by the tether since start, J
float64 elec_energy_generated_j       # cumulative electrical energy into the battery since start, J

bool valid                            # false until the estimator has converged (first events)
bool cable_length_unverified          # copied from WinchSensors: the cable length was restored after a driver
                                      # restart and is not yet confirmed by the operator
