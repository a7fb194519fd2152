# The simulated graph, one container per node, DDS on the host network (docker compose up).
x-node: &node
  image: kite-winch:latest
  build: {context: .., dockerfile: docker/Dockerfile}
  network_mode: host
  ipc: host
  environment:
    ROS_DOMAIN_ID: "42"
    ROS_AUTOMATIC_DISCOVERY_RANGE: LOCALHOST

services:
  sim:
    <<: *node
    command: ros2 run kite_sim sim
  winch_driver:
    <<: *node
    command: ros2 run kite_winch_driver winch_driver --ros-args -p backend:=sim
  estimator:
    <<: *node
    command: ros2 run kite_control estimator
  controller:
    <<: *node
    command: ros2 run kite_control controller
  mavlink_bridge:
    <<: *node
    command: ros2 run kite_control mavlink_bridge
  console:
    <<: *node
    command: ros2 run kite_control console
  # The driver is a lifecycle node: configure and activate it once it is up.
  bringup:
    <<: *node
    command: >
      bash -c "ros2 lifecycle set /winch_driver configure && ros2 lifecycle set /winch_driver activate && sleep infinity"
    depends_on: [winch_driver]
