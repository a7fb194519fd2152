# kite up --profile field: the real winch (Phidgets + Sabertooth) and the MP2028 over a serial radio.
# Serials, channels and pulse limits are the thesis's prototype (8.7, Appendix 1); check them on the day.
description: field prototype; driver on the phidget backend, bridge on the autopilot's radio
# The winch, once for every node (their winch.* parameters; a belt-gear day changes gear_ratio here only)
winch:
  gear_ratio: 3.4285714285714284        # 48/14 chain (belt 60/18 = 3.3333, second field day 2.0)
  capstan_radius_m: 0.021               # thesis 8.7 (0.022 in eq 10.1)
  resistance_ohm: 0.177                 # Table 5.2, eq 8.3
  k_e_vs_per_rad: 0.0491                # eq 9.4
  k_t_nm_per_a: 0.0491                  # eq 9.5
  inertia_kgm2: 0.00067                 # Table 5.2
  friction_nms_per_rad: 0.00027         # Table 5.2
  counts_per_rev: 4096                  # 1024-cycle quadrature encoder (1047)
nodes:
  - name: winch_driver
    package: kite_winch_driver
    executable: winch_driver
    lifecycle: true
    parameters:
      backend: phidget
      autostart: false                      # kite up configures and activates it
      require_hardware_failsafe: true       # a 1061 that refuses RCServo.enableFailsafe does not activate
      cable.store_path: ~/.local/state/kite/cable_length.json   # the length survives a driver restart (unverified)
      # the wiring as found by kite preflight's polarity jog (docs/field-day.md, step 6); the calibration.*
      # values come from field.calibration.yaml beside this file (kite calibrate --profile field)
      polarity.encoder_reversed: false
      polarity.main_current_reversed: false
      polarity.storage_current_reversed: false
      polarity.main_servo_reversed: false
      polarity.storage_servo_reversed: false
  - name: estimator
    package: kite_control
    executable: estimator
    parameters: {}
  - name: controller
    package: kite_control
    executable: controller
    parameters: {}
  - name: mavlink_bridge
    package: kite_control
    executable: mavlink_bridge
    parameters:
      fcu_url: /dev/ttyUSB0,57600             # the MP2028's radio modem
  - name: console
    package: kite_control
    executable: console
    required: false
    parameters:
      port: 8080
      require_preflight: true               # LAUNCH only after a passed kite preflight (at most 30 min old)
      preflight_report: ~/.local/state/kite/preflight.json
shutdown_order: [controller, winch_driver]
