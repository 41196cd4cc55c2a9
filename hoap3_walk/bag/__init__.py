"""rosbag2-compatible MCAP writing and reading."""
