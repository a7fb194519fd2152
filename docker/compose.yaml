# The simulated graph, one container per node, DDS on the host network (docker compose up).
# Each node starts as `kite run` starts it on the development machine. The winch driver autostarts
# (its default: it configures and activates itself, retrying configure until it succeeds), so no
# service drives its lifecycle: a `configure` from outside would race the driver's own and fail.
# The whole graph the operator's way instead, with kite up (which does drive the lifecycle, the
# profile sets autostart false): docker compose --profile graph up graph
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
    command: kite run kite_sim sim
  winch_driver:
    <<: *node
    command: kite run kite_winch_driver winch_driver --ros-args -p backend:=sim -p autostart:=true
  estimator:
    <<: *node
    command: kite run kite_control estimator
  controller:
    <<: *node
    command: kite run kite_control controller
  mavlink_bridge:
    <<: *node
    command: kite run kite_control mavlink_bridge --ros-args -p fcu_url:=udpin:127.0.0.1:14550
  console:
    <<: *node
    command: kite run kite_control console
  recorder:
    <<: *node
    command: kite run kite_control recorder --ros-args -p output_dir:=/bags
    volumes: ["./bags:/bags"]
  graph:
    <<: *node
    profiles: [graph]
    command: kite up --profile sim --headless --record /bags
    volumes: ["./bags:/bags"]
