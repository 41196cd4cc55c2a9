"""teleop_keyboard: drive the robot from a terminal with the keys of teleop_twist_keyboard.

Publishes geometry_msgs/Twist on `cmd_vel` (geometry_msgs/TwistStamped in frame `frame_id` when
`stamped` is true, as Nav2 in Jazzy does). Every key publishes the command it gives; while the robot is
told to move, the command is repeated at `repeat_rate` so that a late subscriber or a receiver with a
command timeout keeps getting it. When stopped nothing is repeated, so a gamepad (`teleop_joy`) can
drive `cmd_vel` meanwhile. With `key_timeout` > 0 the robot stops when no key came for that long (hold a
key: the terminal's auto-repeat keeps it going). The speeds and the command are shown on one status line.

The keys (see `hoap3_walk.teleop.keyboard`) are read from standard input, which must be a terminal;
it is put in raw input mode and restored on every way out (Ctrl-C, SIGINT, SIGTERM, an error). The
keyboard is polled by a steady-clock timer, so it works with `use_sim_time` before `/clock` runs.
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

from geometry_msgs.msg import Twist, TwistStamped
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.task import Future

from hoap3_walk.nodes.diagnostics import publish_diagnostics
from hoap3_walk.nodes.params import declare
from hoap3_walk.nodes.run import run
from hoap3_walk.teleop.keyboard import HELP, KeyAction, KeyboardTeleop, Velocity
from hoap3_walk.teleop.terminal import NotATerminalError, RawTerminal

POLL_PERIOD = 0.02  # s between keyboard polls: 20 ms is below what a typist notices
CLEAR_LINE = "\r\x1b[K"
ACK_WAIT = 1.0  # s the last command may take to be acknowledged at the stop


def twist(velocity: Velocity) -> Twist:
    """A Twist from a planar velocity (m/s, rad/s)."""
    msg = Twist()
    msg.linear.x, msg.linear.y, msg.angular.z = velocity.x, velocity.y, velocity.yaw
    return msg


def publish_velocity(node: Node, publisher: Any, velocity: Velocity, stamped: bool, frame_id: str) -> None:
    """Send `velocity` on cmd_vel: a Twist, or a TwistStamped in `frame_id` stamped with the node's time."""
    if stamped:
        msg = TwistStamped(twist=twist(velocity))
        msg.header.stamp = node.get_clock().now().to_msg()
        msg.header.frame_id = frame_id
        publisher.publish(msg)
    else:
        publisher.publish(twist(velocity))


class TeleopKeyboard(Node):
    """Reads keys from a raw terminal and publishes the commands they give on `cmd_vel`."""

    def __init__(self, terminal: RawTerminal, out: TextIO = sys.stdout) -> None:
        super().__init__("teleop_keyboard")
        linear = declare(
            self, "linear", 0.05, "initial linear speed (m/s); q/z/w/x change it", 0.001, 1.0, read_only=True
        )
        angular = declare(
            self, "angular", 0.3, "initial angular speed (rad/s); q/z/e/c change it", 0.001, 5.0, read_only=True
        )
        max_linear = declare(self, "max_linear", 0.15, "linear speed limit (m/s)", 0.001, 1.0, read_only=True)
        max_angular = declare(self, "max_angular", 1.0, "angular speed limit (rad/s)", 0.001, 5.0, read_only=True)
        repeat_rate = declare(
            self,
            "repeat_rate",
            10.0,
            "rate (Hz) at which a moving command is sent again; 0: only when a key is pressed",
            0.0,
            100.0,
            read_only=True,
        )
        self.key_timeout = declare(
            self, "key_timeout", 0.0, "stop when no key came for this long (s); 0: never", 0.0, 60.0, read_only=True
        )
        self.stamped = declare(
            self, "stamped", False, "publish geometry_msgs/TwistStamped instead of Twist", read_only=True
        )
        self.frame_id = declare(self, "frame_id", "base_link", "frame of the TwistStamped header", read_only=True)
        self.teleop = KeyboardTeleop(linear, angular, max_linear, max_angular)  # ValueError: limits inconsistent

        self.terminal = terminal
        self.out = out
        self.done = Future()  # completed by a quit key or the end of input
        self.last_key = time.monotonic()
        self.publisher = self.create_publisher(TwistStamped if self.stamped else Twist, "cmd_vel", 10)
        steady = Clock(clock_type=ClockType.STEADY_TIME)  # wall time: keys must work before /clock runs
        self.create_timer(POLL_PERIOD, self.poll, clock=steady)
        if repeat_rate > 0.0:
            self.create_timer(1.0 / repeat_rate, self.repeat, clock=steady)
        publish_diagnostics(self, self.teleop.health)
        self.write(HELP.replace("\n", "\r\n") + "\r\n\r\n")
        self.show()

    def write(self, text: str) -> None:
        """Write to the terminal at once."""
        self.out.write(text)
        self.out.flush()

    def show(self, note: str = "") -> None:
        """Redraw the status line, with a note above it when there is one."""
        if note:
            self.write(f"{CLEAR_LINE}{note}\r\n")
        self.write(CLEAR_LINE + self.teleop.status())

    def publish(self, velocity: Velocity) -> None:
        """Send one command on cmd_vel."""
        publish_velocity(self, self.publisher, velocity, self.stamped, self.frame_id)

    def poll(self) -> None:
        """Apply the keys pressed since the last poll."""
        keys = self.terminal.read_keys(0.0)
        if keys is None:  # end of input: stop the robot and quit
            self.publish(self.teleop.stop().velocity)
            self.done.set_result("end of input")
            return
        if not keys:
            if (
                self.key_timeout > 0.0
                and not self.teleop.velocity.is_zero()
                and time.monotonic() - self.last_key > self.key_timeout
            ):
                self.publish(self.teleop.stop().velocity)
                self.show(f"no key for {self.key_timeout:g} s: stopped")
            return
        self.last_key = time.monotonic()
        for key in keys:
            result = self.teleop.press(key)
            self.publish(result.velocity)
            if result.action is KeyAction.QUIT:
                self.done.set_result("quit key")
                return
            self.show(result.note)

    def finish(self) -> None:
        """End the status line; let the last (zero) command reach reliable subscribers before the publisher goes."""
        sys.stdout.write("\n")
        if self.context.ok():
            self.publisher.wait_for_all_acked(Duration(seconds=ACK_WAIT))

    def repeat(self) -> None:
        """Send the moving command again."""
        velocity = self.teleop.velocity
        if not velocity.is_zero():
            self.publish(velocity)


def main(args: list[str] | None = None) -> int:
    """Run teleop_keyboard in the terminal on standard input until Ctrl-C; status 1 without a terminal."""
    try:
        terminal = RawTerminal(sys.stdin.fileno())
    except (NotATerminalError, ValueError, OSError):  # ValueError: stdin closed
        print(
            "teleop_keyboard: standard input is not a terminal; run it in a terminal window "
            "(ros2 run hoap3_walk teleop_keyboard), not from a pipe, a file or a launch file without a tty. "
            "For a gamepad use teleop_joy.",
            file=sys.stderr,
        )
        return 1
    with terminal:
        # the standard executor, as before (the EventsExecutor was never tried with the terminal's timers)
        return run(
            lambda: TeleopKeyboard(terminal),
            args,
            name="teleop_keyboard",
            until=lambda node: node.done,
            kinds=("single",),
            finish=TeleopKeyboard.finish,
        )


if __name__ == "__main__":
    sys.exit(main())
