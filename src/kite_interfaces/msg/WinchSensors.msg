# What the winch's sensors report, converted to SI by the driver (one message per encoder event).
# Sign convention (DESIGN.md section 3): motor angle, speed, voltage and current are positive in
# the pay-out direction, so the main motor current is negative while generating.

# Fault bits (set in fault_flags; the same bits are reported on /diagnostics with their cause).
uint32 FAULT_NONE = 0
uint32 FAULT_COMMAND_STALE = 1        # no fresh /winch/command within the watchdog period
uint32 FAULT_ESTOP = 2                # e-stop service called; latched until re-armed
uint32 FAULT_MAIN_OVERCURRENT = 4     # main drive above peak current or I^2*t above continuous
uint32 FAULT_STORAGE_OVERSPEED = 8    # storage motor above its speed limit
uint32 FAULT_UNDERVOLTAGE = 16        # battery below the under-voltage limit
uint32 FAULT_ENCODER_STALE = 32       # no encoder events while current flows
uint32 FAULT_SENSOR_RANGE = 64        # a raw sensor reading outside its valid range
uint32 FAULT_DEVICE_DETACHED = 128    # a Phidget (or the sim seam) went away
uint32 FAULT_NOT_ARMED = 256          # outputs held neutral until the controller re-arms

std_msgs/Header header                # stamp: time the encoder event was received

int64 encoder_count                   # encoder position from the cable-length reference, counts (4096 per motor
                                      # rev; 0 at zero cable length; polarity.encoder_reversed applied)
float64 encoder_event_time_s          # device time of the encoder event, s (monotonic, irregular)
uint32 encoder_events                 # number of encoder events seen since configure
float64 motor_angle_rad               # main motor shaft angle from the encoder, rad, + pay-out

float64 main_current_a                # main drive current, A, + pay-out (negative when generating)
float64 storage_current_a             # storage drive current, A, + pay-out direction of the drum
float64 battery_voltage_v             # battery terminal voltage, V

float64 main_sensor_ratio             # raw 1122 reading of the main current sensor, voltage ratio 0..1
float64 storage_sensor_ratio          # raw 1122 reading of the storage current sensor, voltage ratio 0..1
float64 battery_sensor_v              # raw 1135 reading of the battery sensor, sensor volts 0..5

float64 main_applied_voltage_v        # voltage last applied to the main drive (after clamping), V
float64 storage_applied_voltage_v     # voltage last applied to the storage drive (after clamping), V
float64 main_pulse_us                 # pulse width last written to the main drive channel, us
float64 storage_pulse_us              # pulse width last written to the storage drive channel, us

uint32 fault_flags                    # OR of FAULT_* bits active now
bool cable_length_unverified          # the length reference was restored after a driver restart and not yet
                                      # confirmed by the operator (set_cable_length confirm)
