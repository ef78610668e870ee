"""The cell cycle: grasp when a grasp is good, push when it pays (rclpy-free core + node)."""
