"""teleop_joy: drive the robot with a gamepad: sensor_msgs/Joy on `joy` to `cmd_vel`, with a dead-man button.

Run ROS's `joy` node (or anything publishing sensor_msgs/Joy) beside it. The robot moves only while
the dead-man button is held; releasing it publishes one zero command, and nothing is published while it
is up, so other sources can use `cmd_vel`. Axes, scales, dead zone and button are parameters (see
`hoap3_walk.teleop.joy.JoyConfig` for the defaults and the sign conventions). A Joy message with too
few axes or buttons, or a NaN, infinite or out-of-range axis, is refused with the reason logged; if
only such messages (or none) arrive for `timeout` seconds while the button is held, the robot is
stopped. Publishes geometry_msgs/Twist, or TwistStamped in `frame_id` when `stamped` is true.
"""

from __future__ import annotations

import sys
import time

from geometry_msgs.msg import Twist, TwistStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import Joy

from hoap3_walk.nodes.diagnostics import publish_diagnostics
from hoap3_walk.nodes.params import declare
from hoap3_walk.nodes.run import run
from hoap3_walk.nodes.teleop_keyboard import publish_velocity
from hoap3_walk.teleop.joy import MAX_INDEX, JoyConfig, JoyError, JoyTeleop
from hoap3_walk.teleop.keyboard import Velocity

TIMEOUT_CHECK_PERIOD = 0.05  # s


class TeleopJoy(Node):
    """Maps Joy messages to cmd_vel while the dead-man button is held."""

    def __init__(self) -> None:
        super().__init__("teleop_joy")
        defaults = JoyConfig()
        axes = {}
        for name, what in (
            ("axis_linear_x", "forward velocity"),
            ("axis_linear_y", "leftward velocity"),
            ("axis_angular", "turn rate"),
        ):
            axes[name] = declare(
                self,
                name,
                getattr(defaults, name),
                f"Joy axis index driving the {what}; -1: none",
                -1,
                MAX_INDEX,
                read_only=True,
            )
        config = JoyConfig(
            **axes,
            scale_linear_x=declare(
                self,
                "scale_linear_x",
                defaults.scale_linear_x,
                "forward velocity at full deflection (m/s)",
                -1.0,
                1.0,
                read_only=True,
            ),
            scale_linear_y=declare(
                self,
                "scale_linear_y",
                defaults.scale_linear_y,
                "leftward velocity at full deflection (m/s)",
                -1.0,
                1.0,
                read_only=True,
            ),
            scale_angular=declare(
                self,
                "scale_angular",
                defaults.scale_angular,
                "counter-clockwise turn rate at full deflection (rad/s)",
                -5.0,
                5.0,
                read_only=True,
            ),
            deadman_button=declare(
                self,
                "deadman_button",
                defaults.deadman_button,
                "Joy button index that must be held for the robot to move",
                0,
                MAX_INDEX,
                read_only=True,
            ),
            deadzone=declare(
                self,
                "deadzone",
                defaults.deadzone,
                "fraction of stick travel around the centre that counts as zero",
                0.0,
                0.9,
                read_only=True,
            ),
            timeout=declare(
                self,
                "timeout",
                defaults.timeout,
                "stop when no good Joy message came for this long while the dead-man button was held (s); 0: never",
                0.0,
                10.0,
                read_only=True,
            ),
        )  # ValueError: the same axis twice
        self.stamped = declare(
            self, "stamped", False, "publish geometry_msgs/TwistStamped instead of Twist", read_only=True
        )
        self.frame_id = declare(self, "frame_id", "base_link", "frame of the TwistStamped header", read_only=True)
        self.teleop = JoyTeleop(config)
        self.refused = 0
        self.publisher = self.create_publisher(TwistStamped if self.stamped else Twist, "cmd_vel", 10)
        self.create_subscription(Joy, "joy", self.on_joy, 10)
        # steady clock: a silent gamepad must be stopped even when /clock has stopped too
        self.create_timer(TIMEOUT_CHECK_PERIOD, self.check_timeout, clock=Clock(clock_type=ClockType.STEADY_TIME))
        publish_diagnostics(self, lambda: self.teleop.health(time.monotonic()))
        self.get_logger().info(
            f"hold button {config.deadman_button} to move: axis {config.axis_linear_x} -> x "
            f"({config.scale_linear_x:g} m/s), axis {config.axis_linear_y} -> y ({config.scale_linear_y:g} m/s), "
            f"axis {config.axis_angular} -> yaw ({config.scale_angular:g} rad/s)"
        )

    def publish(self, velocity: Velocity) -> None:
        """Send one command on cmd_vel."""
        publish_velocity(self, self.publisher, velocity, self.stamped, self.frame_id)

    def on_joy(self, msg: Joy) -> None:
        """Publish the command of one gamepad state, or refuse the message with the reason."""
        try:
            velocity = self.teleop.update(list(msg.axes), list(msg.buttons), time.monotonic())
        except JoyError as error:
            self.refused += 1
            self.get_logger().warn(f"joy refused: {error}", throttle_duration_sec=2.0)
            return
        if velocity is not None:
            self.publish(velocity)

    def check_timeout(self) -> None:
        """Stop a robot whose gamepad went silent with the dead-man button held."""
        velocity = self.teleop.check_timeout(time.monotonic())
        if velocity is not None:
            self.get_logger().warn(f"no good joy message for {self.teleop.config.timeout:g} s: stopped")
            self.publish(velocity)


def main(args: list[str] | None = None) -> int:
    """Run teleop_joy until Ctrl-C or SIGTERM; bad parameters end it at once with the reason (status 1)."""
    return run(TeleopJoy, args, name="teleop_joy")


if __name__ == "__main__":
    sys.exit(main())
