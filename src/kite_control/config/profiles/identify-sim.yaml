# kite up --profile identify-sim --record DIR: the simulator and the driver only, for the Figure 9.3
# identification test; nothing else commands the driver while `kite identify --sequence --run` does.
description: winch identification test on the simulator (sim + driver, no controller)
nodes:
  - name: sim
    package: kite_sim
    executable: sim
    parameters:
      scenario: baseline
  - name: winch_driver
    package: kite_winch_driver
    executable: winch_driver
    lifecycle: true
    parameters:
      backend: sim
      autostart: false
shutdown_order: [winch_driver]
