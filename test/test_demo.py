"""`hoap3-walk demo`: its failures are clear and immediate.

The end-to-end walk (issue 6) is not in the suite yet: in the full seven-process graph the robot still
falls on the way (see the issue note), and a test that fails is no use on main.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]
DATA = Path(__file__).parent / "data"


def demo(*args, timeout=600):
    command = [str(Path(sys.prefix) / "bin" / "hoap3-walk"), "demo", *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout, env=os.environ.copy())


def test_an_unreachable_goal_ends_at_once_with_the_reason(tmp_path):
    result = demo("--world", str(DATA / "short_world.yaml"), "--goal", "0.55", "0.85", "0", "--out",
                  str(tmp_path / "x"), timeout=120)
    assert result.returncode == 1
    assert "no path" in result.stderr and "GOAL_IN_OBSTACLE" in result.stderr


def test_a_bad_world_file_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("bounds: [0, 0, 1]\n")
    result = demo("--world", str(bad), timeout=120)
    assert result.returncode == 2 and "bad.yaml" in result.stderr
