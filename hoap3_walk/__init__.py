"""hoap3_walk: walking gait generation with foot placement control for a simulated HOAP-3.

Core areas (numpy only, no rclpy): model, ik, gait, balance, realtime, planning, sim, bag.
ROS 2 shell: nodes. Command line: cli (`hoap3-walk`).
"""

__version__ = "0.1.0"
