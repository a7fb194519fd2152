# kite up --profile identify-field --record DIR: the real winch's driver alone (Phidgets + Sabertooth), for
# the Figure 9.3 identification test with the tether off the capstan (docs/field-day.md, step 9); nothing
# else commands the driver while `kite identify --sequence --run` does. It loads the field profile's
# calibration (kite calibrate --profile field writes field.calibration.yaml beside it): R, K_e and K_t come
# out of the calibrated current, not the datasheet's.
description: winch identification test on the field prototype (driver on the phidget backend, no controller)
winch:
  gear_ratio: 3.4285714285714284        # 48/14 chain, as field.yaml (a belt-gear day: --set winch.gear_ratio=3.3333)
  capstan_radius_m: 0.021
  counts_per_rev: 4096
nodes:
  - name: winch_driver
    package: kite_winch_driver
    executable: winch_driver
    lifecycle: true
    parameters:
      backend: phidget
      autostart: false                      # kite up configures and activates it
      require_hardware_failsafe: true       # a 1061 that refuses RCServo.enableFailsafe does not activate
      cable.store_path: ~/.local/state/kite/cable_length.json
      polarity.encoder_reversed: false        # as field.yaml (keep the two alike)
calibration: field.calibration.yaml       # the field profile's (the same winch and sensors)
shutdown_order: [winch_driver]
