# The same workspace on the official ROS 2 Kilted image, for machines with a Docker engine and a
# full ROS install. (Our development and CI machines have no Docker engine: this file is not built
# there; see README.md beside it.)
FROM ros:kilted-ros-base

RUN apt-get update && apt-get install -y --no-install-recommends \
      python3-pip python3-numpy python3-yaml python3-matplotlib python3-websockets \
      ros-kilted-diagnostic-msgs ros-kilted-sensor-msgs ros-kilted-std-srvs ros-kilted-lifecycle-msgs \
      ros-kilted-rosbag2-storage-mcap libusb-1.0-0 \
    && rm -rf /var/lib/apt/lists/*
# Pure-Python libraries the ROS distribution does not package; same pins as constraints.txt.
COPY constraints.txt /tmp/constraints.txt
RUN pip3 install --break-system-packages --no-deps \
      $(grep -E '^(pymavlink|mcap|mcap-ros2-support|phidget22|rosbags|fastcrc|lxml)==' /tmp/constraints.txt)

WORKDIR /ws
COPY src/ src/
RUN . /opt/ros/kilted/setup.sh && colcon build --cmake-args -DBUILD_TESTING=OFF

COPY docker/entrypoint.sh /entrypoint.sh
ENTRYPOINT ["/entrypoint.sh"]
CMD ["ros2", "run", "kite_sim", "sim"]
