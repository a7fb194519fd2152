# kite up --profile sim: the whole graph against the simulator, each node its own process.
# Parameters here are the ones the nodes need for the sim; everything else keeps the node's default.
# kite up adds: --record DIR (recorder.output_dir), --console-port P (console.port),
# --mode auto|adaptive (sim.start_airborne, controller.start_mode), --set NODE.PARAM=VALUE.
description: simulated winch, glider and autopilot; driver on the sim backend
# The winch, once for every node (their winch.* parameters): the baseline scenario's chain gear
winch:
  gear_ratio: 3.4285714285714284        # 48/14 chain
  capstan_radius_m: 0.021
nodes:
  - name: sim
    package: kite_sim
    executable: sim
    parameters:
      scenario: baseline
      mavlink_url: udpout:127.0.0.1:14550   # the sim is the MP2028; the bridge listens on 14550
  - name: winch_driver
    package: kite_winch_driver
    executable: winch_driver
    lifecycle: true
    parameters:
      backend: sim                          # hardware seam topics /hw/encoder, /hw/analog, /hw/servo
      autostart: false                      # kite up configures and activates it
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
      fcu_url: udpin:127.0.0.1:14550
  - name: console
    package: kite_control
    executable: console
    required: false                         # losing the page does not stop the winch
    parameters:
      port: 8080
# Safe order: the controller stops first, then the driver goes neutral, then the rest.
shutdown_order: [controller, winch_driver]
