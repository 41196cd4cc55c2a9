"""teleop_joy over real DDS: Joy in on `joy`, Twist out on `cmd_vel`, only while the dead-man button is held."""

import math
import time

import pytest
from conftest import wait_until
from geometry_msgs.msg import Twist
from sensor_msgs.msg import Joy

pytestmark = pytest.mark.ros


def joy(axes, buttons) -> Joy:
    return Joy(axes=[float(a) for a in axes], buttons=list(buttons))


def planar(msg: Twist) -> tuple[float, float, float]:
    return msg.linear.x, msg.linear.y, msg.angular.z


class Gamepad:
    """A Joy publisher and a cmd_vel subscriber in the test process."""

    def __init__(self, node) -> None:
        self.node = node
        self.commands: list[Twist] = []
        self.publisher = node.create_publisher(Joy, "/joy", 10)
        node.create_subscription(Twist, "/cmd_vel", self.commands.append, 50)

    def connected(self) -> bool:
        return self.node.count_subscribers("/joy") >= 1 and self.node.count_publishers("/cmd_vel") >= 1

    def hold_until(self, msg: Joy, expected, timeout: float = 15.0) -> bool:
        """Publish `msg` at 20 Hz (as the joy driver repeats) until the last command is `expected`."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.publisher.publish(msg)
            if self.commands and planar(self.commands[-1]) == pytest.approx(expected, abs=1e-9):
                return True
            time.sleep(0.05)
        return False


AXES = [0.0] * 6
HELD = [0, 0, 0, 0, 1, 0]
RELEASED = [0] * 6


@pytest.fixture
def gamepad(start_node, listener):
    def start(*params: str):
        process = start_node("teleop_joy", "deadzone:=0.0", *params)
        pad = Gamepad(listener("joy_test", sim_time=False))
        assert wait_until(pad.connected, 60), process.output
        return process, pad

    return start


def test_joy_moves_while_held_and_sends_one_zero_when_released(gamepad):
    _, pad = gamepad("timeout:=0.0")
    pad.publisher.publish(joy([0.0, 1.0, 0, 0, 0, 0], RELEASED))  # not held: nothing
    assert pad.hold_until(joy([0.5, 1.0, 0.0, -1.0, 0.0, 0.0], HELD), (0.05, -0.03, 0.15))
    released = joy([0.5, 1.0, 0.0, -1.0, 0.0, 0.0], RELEASED)
    assert pad.hold_until(released, (0.0, 0.0, 0.0))
    first_zero = next(i for i, m in enumerate(pad.commands) if planar(m) == (0.0, 0.0, 0.0))
    assert all(planar(m) == pytest.approx((0.05, -0.03, 0.15)) for m in pad.commands[:first_zero])
    for _ in range(6):  # the driver keeps sending the released state: no further commands
        pad.publisher.publish(released)
    assert pad.hold_until(joy([0.0, 0.2, 0, 0, 0, 0], HELD), (0.01, 0.0, 0.0))  # a marker, after them in order
    assert planar(pad.commands[first_zero + 1]) == pytest.approx((0.01, 0.0, 0.0))


def test_joy_axes_scales_and_button_are_parameters(gamepad):
    _, pad = gamepad(
        "axis_linear_x:=2",
        "axis_linear_y:=-1",
        "axis_angular:=5",
        "scale_linear_x:=-0.1",
        "scale_angular:=1.0",
        "deadman_button:=0",
    )
    assert pad.hold_until(joy([1.0, 1.0, 0.5, 1.0, 0.0, -0.25], [1]), (-0.05, 0.0, -0.25))


@pytest.mark.parametrize(
    ("axes", "buttons", "reason"),
    [
        ([0.0, 1.0], HELD, "joy refused: 2 axes, the mapping needs at least 4"),
        ([0.0, math.nan, 0.0, 0.0], HELD, "joy refused: axis 1 is nan, not a finite number"),
        ([0.0, 1.0, 0.0, 0.0], [1, 1], "joy refused: 2 buttons, the dead-man button 4 needs at least 5"),
        ([0.0, 3.0, 0.0, 0.0], HELD, r"joy refused: axis 1 is 3.0, outside [-1, 1]"),
    ],
)
def test_bad_joy_messages_are_refused_with_a_reason(gamepad, axes, buttons, reason):
    process, pad = gamepad("timeout:=0.0")
    before, after = (0.025, 0.0, 0.0), (-0.025, 0.0, 0.0)
    assert pad.hold_until(joy([0.0, 0.5, 0, 0, 0, 0], HELD), before)
    pad.publisher.publish(joy(axes, buttons))
    assert process.wait_for_output(reason, 15), process.output
    assert pad.hold_until(joy([0.0, -0.5, 0, 0, 0, 0], HELD), after)  # and it still works
    # commands arrive in order: the bad message gave none of its own between the two good states
    values = [planar(m) for m in pad.commands]
    assert all(v == pytest.approx(before) or v == pytest.approx(after) for v in values), values


def test_a_silent_gamepad_with_the_button_held_is_stopped(gamepad):
    process, pad = gamepad("timeout:=0.3")
    assert pad.hold_until(joy([0.0, 1.0, 0, 0, 0, 0], HELD), (0.05, 0.0, 0.0))
    assert wait_until(lambda: planar(pad.commands[-1]) == (0.0, 0.0, 0.0), 15)  # no more Joy: stopped
    assert process.wait_for_output("no good joy message for 0.3 s: stopped", 5)


def test_bad_parameters_stop_the_node_with_a_reason(start_node):
    process = start_node("teleop_joy", "axis_linear_y:=1")
    assert process.wait(timeout=60) == 1
    assert "the same axis drives two components" in process.output
    process = start_node("teleop_joy", "deadman_button:=-3")
    assert process.wait(timeout=60) == 1
    assert "deadman_button" in process.output
