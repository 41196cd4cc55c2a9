"""The health statuses every node publishes on /diagnostics."""

import pytest
import rclpy.logging
from diagnostic_msgs.msg import DiagnosticStatus

from hoap3_walk.diagnostics import Health, Level, format_value
from hoap3_walk.nodes.diagnostics import log_in_order, status_message


def test_levels_are_diagnostic_msgs_levels():
    assert [int(level) for level in Level] == [
        DiagnosticStatus.OK[0],
        DiagnosticStatus.WARN[0],
        DiagnosticStatus.ERROR[0],
        DiagnosticStatus.STALE[0],
    ]


def test_a_status_needs_a_message():
    with pytest.raises(ValueError, match="needs a message"):
        Health(Level.OK, "")


def test_values_are_text_as_key_values_carry_them():
    assert [format_value(v) for v in (True, False, 3, 0.123456, "x")] == ["true", "false", "3", "0.1235", "x"]


def test_a_status_message_is_named_after_the_node_with_its_level_and_values():
    msg = status_message("gait_generator", Health(Level.WARN, "standing, open loop", {"steps_taken": "0"}))
    assert msg.level == DiagnosticStatus.WARN and msg.name == "gait_generator"
    assert msg.message == "standing, open loop" and msg.hardware_id == "hoap3_sim"
    assert [(kv.key, kv.value) for kv in msg.values] == [("steps_taken", "0")]


def test_lines_of_every_level_are_logged_in_their_order_call_after_call(capfd):
    # rclpy refuses a call site whose severity changes between calls: levels mixed in any order must work
    logger = rclpy.logging.get_logger("log_in_order_test")
    log_in_order(logger, [("info", "one"), ("warning", "two"), ("error", "three"), ("info", "four")])
    log_in_order(logger, [("error", "five"), ("warning", "six"), ("info", "seven")])
    lines = [line for line in capfd.readouterr().err.splitlines() if "log_in_order_test" in line]
    assert [line.split()[0] for line in lines] == [
        "[INFO]",
        "[WARN]",
        "[ERROR]",
        "[INFO]",
        "[ERROR]",
        "[WARN]",
        "[INFO]",
    ]
    assert [line.rsplit(": ", 1)[1] for line in lines] == ["one", "two", "three", "four", "five", "six", "seven"]
