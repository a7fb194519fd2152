# The controller's demand on the two drives (controller -> driver), at the control rate.
# Voltages are positive in the pay-out direction; launch drives the main motor at -24 V.
std_msgs/Header header                # stamp: when the command was computed
builtin_interfaces/Time source_stamp  # header stamp of the WinchSensors reading it was computed from (the
                                      # WinchState that carries it, or the raw reading of the current guard);
                                      # any subscriber measures sensor -> command as receive time - this
float64 main_voltage_v                # main drive voltage demand, V, -24..24
float64 storage_voltage_v             # storage drive voltage demand, V, -24..24 (beyond +-12: launch overdrive)
uint64 sequence                       # increments by one per command; the driver reports gaps
bool arm                              # true re-arms a driver latched by the watchdog (not an e-stop)
