"""The in-process walking benchmarks in their quick modes: `bench gait`, `bench walk`, `bench balance`.

Their figures are measured by the full runs; these check that each runs through the CLI, writes the keys
its issue names, and that what they simulate is sound (no fall where the full run has none, the CoM on
its target, footprints where they were planned). Speeds are not asserted: the machines are shared.
"""

import json
import subprocess
from pathlib import Path

import pytest

import hoap3_walk
from hoap3_walk.bench import common
from hoap3_walk.cli import main


def run_bench(name: str, tmp_path) -> dict:
    out = tmp_path / f"{name}.json"
    assert main(["bench", name, "--quick", "--json", str(out)]) == 0
    return json.loads(out.read_text())


def test_gait_quick_mode_generates_postures_on_their_com_targets(tmp_path):
    result = run_bench("gait", tmp_path)
    assert result["benchmark"] == "gait" and result["frames"] == 500
    for prefix in ("", "static_"):
        assert result[f"{prefix}postures_per_s"] > 0
        assert result[f"{prefix}com_residual_max_m"] < 1e-3  # the generator's own tolerance
        assert result[f"{prefix}steps"] >= 3
    assert result["speedup_vs_paper_fps"] == result["postures_per_s"] / result["paper_postures_per_s"]


@pytest.mark.timeout(300)  # pybullet walks of every scenario on a loaded 2-core machine
def test_walk_quick_mode_walks_every_scenario_on_its_planned_footprints(tmp_path):
    result = run_bench("walk", tmp_path)
    assert [s["name"] for s in result["scenarios"]] == [
        "forward",
        "backward",
        "turn_left",
        "turn_right",
        "side_left",
        "side_right",
        "arc",
        "fast_forward",
        "fast_side_left",
        "fast_turn_left",
    ]
    for scenario in result["scenarios"]:
        assert not scenario["fell"] and scenario["steps"] >= 6, scenario["name"]
        assert scenario["foot_placement_max_m"] <= 0.005, scenario["name"]  # #3: every landing within 5 mm
        assert scenario["speed_mps"] > 0 or scenario["turn_rate_dps"] > 0, scenario["name"]
    assert 0 < result["foot_placement_rms_m"] <= 0.003
    assert result["steps_per_stability_trial"] == 8
    assert result["max_stable_forward_speed_mps"] > 0 and result["max_turn_rate_dps"] > 0


@pytest.mark.timeout(300)  # pybullet walks of every scenario on a loaded 2-core machine
def test_balance_quick_mode_draws_the_papers_figures_and_keeps_the_slow_walk_up(tmp_path):
    result = run_bench("balance", tmp_path)
    assert not result["slow"]["fell_off"] and not result["slow"]["fell_on"]
    assert not result["fast"]["fell_on"]  # with the balance control the fast walk stands
    # the control brings the CoP closer to its reference where it matters: the fast walk (the full run: -40 %)
    assert result["fast"]["cop_dev_rms_on_m"] < 0.8 * result["fast"]["cop_dev_rms_off_m"]
    assert result["max_stable_speed_on_mps"] >= result["max_stable_speed_off_mps"] > 0
    for key in ("fig5_png", "fig9_png"):
        with open(result[key], "rb") as png:
            assert png.read(8) == b"\x89PNG\r\n\x1a\n"


def test_a_benchmark_names_the_commit_of_its_checkout_and_an_installed_copy_its_package_version(tmp_path):
    described = subprocess.run(
        ["git", "describe", "--always", "--dirty", "--tags"], capture_output=True, text=True, cwd=Path(__file__).parent
    ).stdout.strip()
    assert common.version() == described  # this test imports the checkout's package
    # An installed copy, even one in a .venv inside a checkout, is not that checkout's code.
    installed = tmp_path / ".venv" / "lib" / "site-packages" / "hoap3_walk" / "bench" / "common.py"
    installed.parent.mkdir(parents=True)
    (tmp_path / ".git").mkdir()
    assert common.version(installed) == hoap3_walk.__version__
