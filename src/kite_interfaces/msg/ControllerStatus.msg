# The phase machine's state (controller -> console), at >= 10 Hz.
uint8 MODE_STOP = 0                   # drives ramped to zero (Figure 10.12), then held at zero
uint8 MODE_LAUNCH = 1                 # launch profile (Figure 10.3)
uint8 MODE_DEPLOY = 2                 # reel-out at a set current (Figure 10.8)
uint8 MODE_RETRIEVE = 3               # reel-in at a low current (10.3.3)
uint8 MODE_AUTO = 4                   # relay DEPLOY <-> RETRIEVE at the cable-length limits (Chapter 6)
uint8 MODE_ADAPTIVE = 5               # AUTO with set-points chosen from the estimated state
uint8 MODE_FAULT = 6                  # a hard limit or lost input: drives safe, waits for the operator

uint8 PHASE_NONE = 0                  # not cycling
uint8 PHASE_REEL_OUT = 1              # AUTO/ADAPTIVE: deploying
uint8 PHASE_REEL_IN = 2               # AUTO/ADAPTIVE: retrieving

uint32 LIMIT_CABLE_MIN = 1            # cable at or below the hard minimum length
uint32 LIMIT_CABLE_MAX = 2            # cable at or above the hard maximum length
uint32 LIMIT_CURRENT_PEAK = 4         # main current demand clipped to the peak limit
uint32 LIMIT_CURRENT_CONT = 8         # main current demand clipped by the continuous (I^2 t) limit
uint32 LIMIT_TENSION_LOW = 16         # tension below the margin above zero
uint32 LIMIT_VOLTAGE = 32             # voltage demand clipped to the battery voltage
uint32 LIMIT_STALE_ESTIMATE = 64      # /winch/state older than its timeout
uint32 LIMIT_LINK_LOST = 128          # autopilot link lost
uint32 LIMIT_DRIVER_FAULT = 256       # the driver reports a fault
uint32 LIMIT_CABLE_BREAK = 512        # cable break detected (estimated tension lost while flying)
uint32 LIMIT_STALL = 1024             # glider stall detected (low airspeed, nose above the set-point)
uint32 LIMIT_TENSION_HIGH = 2048      # main current capped at the steady tension of Table 7.5's 150 N
uint32 LIMIT_AIRSPEED_LOW = 4096      # pitch set-point lowered: airspeed near the stall
uint32 LIMIT_ENVELOPE = 8192          # pitch set-point trimmed to hold the tension inside its bounds
uint32 LIMIT_OVERHEAD = 16384         # AUTO: reel-in ended early, the glider near overhead (over the winch)

std_msgs/Header header
uint8 mode                            # MODE_*
uint8 phase                           # PHASE_* within AUTO/ADAPTIVE
string mode_name                      # human-readable mode, e.g. "AUTO"
float64 time_in_mode_s                # s since the mode was entered (the mode clock)

float64 deploy_current_a              # reel-out current set-point magnitude, A (main current = -this)
float64 retrieve_current_a            # reel-in current set-point, A
float64 storage_current_a             # storage drum tension current set-point, A
float64 launch_time_s                 # launch profile total time tTot, s
float64 cable_min_m                   # relay: switch to reel-out at this length, m
float64 cable_max_m                   # relay: switch to reel-in at this length, m
float64 pitch_deploy_rad              # pitch set-point while reeling out, rad
float64 pitch_retrieve_rad            # pitch set-point while reeling in, rad
float64 pitch_setpoint_rad            # pitch set-point being sent now, rad
float64 spoiler                       # spoiler set-point being sent now, 0 retracted - 1 full (ADAPTIVE reel-in)

float64 main_voltage_cmd_v            # last main drive command, V
float64 storage_voltage_cmd_v         # last storage drive command, V

uint32 cycle_count                    # completed pumping cycles
CycleStats last_cycle                 # the most recent completed cycle (index 0: none yet)
CycleStats[] cycles                   # the last completed cycles (at most 20), oldest first

uint32 limit_flags                    # OR of LIMIT_* active now

string last_transition_reason         # why the last mode change (or refusal) happened
