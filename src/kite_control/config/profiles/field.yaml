# kite up --profile field: the real winch (Phidgets + Sabertooth) and the MP2028 over a serial radio.
description: field prototype; driver on the phidget backend, bridge on the autopilot's radio
nodes:
  - name: winch_driver
    package: kite_winch_driver
    executable: winch_driver
    lifecycle: true
    parameters: {}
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
    parameters: {}
  - name: console
    package: kite_control
    executable: console
    parameters: {}
shutdown_order: [controller, winch_driver]
