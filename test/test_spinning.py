"""The `executor` parameter of every node: both executors carry messages, a bad choice is refused."""

import pytest
from conftest import wait_until
from test_teleop_joy import AXES, HELD, Gamepad, joy

pytestmark = pytest.mark.ros


@pytest.mark.parametrize("executor", ["events", "single"])
def test_a_node_works_on_either_executor(start_node, listener, executor):
    """teleop_joy turns a Joy into a cmd_vel (a subscription, a publisher and a timer) on both executors."""
    process = start_node("teleop_joy", "deadzone:=0.0", "timeout:=0.0", f"executor:={executor}")
    pad = Gamepad(listener(f"joy_{executor}", sim_time=False))
    assert wait_until(pad.connected, 60), process.output
    axes = list(AXES)
    axes[1] = 1.0  # full forward: the default scale, 0.05 m/s
    assert pad.hold_until(joy(axes, HELD), (0.05, 0.0, 0.0)), process.output
    assert process.stop() == 0, process.output  # Ctrl-C ends it cleanly on either


@pytest.mark.parametrize(
    "node, choice, allowed", [("balance_controller", "threads", "events, single"), ("recorder", "events", "single")]
)
def test_an_executor_that_is_not_offered_is_refused_with_the_choices(start_node, tmp_path, node, choice, allowed):
    process = start_node(node, f"executor:={choice}", f"output:={tmp_path / 'run.mcap'}")
    assert process.wait(60) == 1, process.output
    assert f"executor must be one of {allowed}, got '{choice}'" in process.output
