"""Teleoperation without ROS: keyboard keys and gamepad axes to body velocity commands.

`keyboard` holds the key map and speed keys of `teleop_twist_keyboard` as a small state machine,
`joy` the gamepad mapping with its dead-man button. The nodes `teleop_keyboard` and `teleop_joy` only
read the terminal or the `joy` topic and publish what these return on `cmd_vel`.
"""

from hoap3_walk.teleop.joy import JoyConfig, JoyError, JoyTeleop
from hoap3_walk.teleop.keyboard import KeyboardTeleop, KeyResult, Velocity

__all__ = ["JoyConfig", "JoyError", "JoyTeleop", "KeyResult", "KeyboardTeleop", "Velocity"]
