"""rosbag2-compatible MCAP writing and reading (no rclpy).

- `writer.BagWriter`: what `ros2 bag record -s mcap` writes (profile ros2, ros2msg schemas, cdr
  channels with offered_qos_profiles, the rosbag2 metadata record), flushed often enough that a killed
  writer loses at most `flush_period`.
- `reader.BagReader`: validates a whole file (missing, not MCAP, corrupt, truncated: clear errors)
  before yielding `BagMessage(topic, type, qos, log_time, publish_time, data)` in log-time order;
  recovers the complete chunks of a killed recording with `allow_truncated=True`.
- `schema`: ros2msg schema text from the installed .msg files; `qos`: the QoS YAML; `cdr` and `tf`:
  tf2_msgs/TFMessage encoding and the /tf, /tf_static transforms of a recording.
"""
