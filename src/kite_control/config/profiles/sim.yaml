# kite up --profile sim: the whole graph against the simulator, each node its own process.
description: simulated winch, glider and autopilot; driver on the sim backend
nodes:
  - name: sim
    package: kite_sim
    executable: sim
    parameters: {}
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
# Safe order: the controller stops first, then the driver goes neutral, then the rest.
shutdown_order: [controller, winch_driver]
