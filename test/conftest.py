"""Test set-up shared by every test: a DDS domain of this run's own, discovery kept on this machine."""

import os
import sys

# Before any rclpy.init(): this run's nodes must not hear another run's (nor a developer's graph).
os.environ["ROS_DOMAIN_ID"] = str(20 + os.getpid() % 200)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
