# Hardware seam (driver sim backend -> sim): the AdvancedServo 1061 outputs into the Sabertooth.
std_msgs/Header header
float64 main_pulse_us                 # channel 3, main drive: 1000 full reverse, 1500 stop, 2000 full forward
float64 storage_pulse_us              # channel 4, storage drive: 1250..1750 (+-12 V of 24 V)
bool engaged                          # false: no pulses (the Sabertooth's R/C timeout stops the motors)
