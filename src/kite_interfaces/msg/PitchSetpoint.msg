# Pitch the controller asks the autopilot to hold (controller -> bridge), >= 5 Hz while flying.
std_msgs/Header header
float64 pitch_rad                     # pitch set-point, rad, nose up positive
