# One completed pumping cycle (reel-out then reel-in), as the controller accounted it.
uint32 index                          # cycle number, from 1
float64 start_time_s                  # controller time at the start of the reel-out phase, s
float64 duration_s                    # reel-out + reel-in duration, s
float64 mech_energy_j                 # mechanical energy delivered by the tether over the cycle, J
float64 elec_energy_generated_j       # electrical energy into the battery over the cycle, J (+ generation)
float64 mean_mech_power_w             # mech_energy_j / duration_s, W
float64 mean_elec_power_w             # elec_energy_generated_j / duration_s, W
float64 efficiency                    # elec / mech over the cycle, 0..1 (0 when mech <= 0)
float64 cable_min_m                   # shortest cable length in the cycle, m
float64 cable_max_m                   # longest cable length in the cycle, m
