"""`hoap3-walk demo` end to end on a short world: real nodes, real DDS, real pybullet."""

import json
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


def test_short_demo_reaches_the_goal_without_contact_and_writes_everything(tmp_path):
    out = tmp_path / "run"
    result = demo("--world", str(DATA / "short_world.yaml"), "--out", str(out), "--timeout", "120")
    assert result.returncode == 0, result.stdout + result.stderr
    summary = json.loads((out / "summary.json").read_text())
    keys = {"reached_goal", "goal_error_m", "goal_heading_error_deg", "steps", "falls", "min_obstacle_distance_m",
            "robot_obstacle_contacts", "path_deviation_rms_m", "sim_time_s", "wall_time_s"}
    assert keys <= summary.keys()
    assert summary["reached_goal"] and summary["falls"] == 0 and summary["robot_obstacle_contacts"] == 0
    assert summary["goal_error_m"] <= 0.05 and summary["goal_heading_error_deg"] <= 10
    for name in ("footprints.png", "cop.png", "filmstrip.png", "run.mcap"):
        assert (out / name).stat().st_size > 1000, name
    assert "hoap3-walk demo summary" in result.stdout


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
