# kite up --profile field: the real winch (Phidgets + Sabertooth) and the MP2028 over a serial radio.
# Serials, channels and pulse limits are the thesis's prototype (8.7, Appendix 1); check them on the day.
description: field prototype; driver on the phidget backend, bridge on the autopilot's radio
nodes:
  - name: winch_driver
    package: kite_winch_driver
    executable: winch_driver
    lifecycle: true
    parameters:
      backend: phidget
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
      fcu_url: /dev/ttyUSB0,57600             # the MP2028's radio modem
  - name: console
    package: kite_control
    executable: console
    required: false
    parameters:
      port: 8080
shutdown_order: [controller, winch_driver]
