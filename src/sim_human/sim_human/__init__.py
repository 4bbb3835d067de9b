"""SimDRLSR's simulated human, its room and the robot's camera, in simulated time (no rclpy)."""
