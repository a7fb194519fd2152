"""The winch and its hardware as plain Python (no rclpy): what the driver, the estimator, the controller, the
simulator, the bag tools and the console all need to agree on."""
