# Pitch and spoiler the controller asks the autopilot to hold (controller -> bridge), >= 5 Hz while flying.
std_msgs/Header header
float64 pitch_rad                     # pitch set-point, rad, nose up positive
float64 spoiler                       # spoiler set-point, 0 retracted - 1 full (thesis 5.3)
