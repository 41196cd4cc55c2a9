"""`hoap3-walk bench sim --quick`: the keys the issue asks for, from a standing robot that did not fall."""

import argparse

import pytest

from hoap3_walk.bench import sim


def test_quick_sim_benchmark_reports_steps_per_second_and_realtime_factor():
    result = sim.run(argparse.Namespace(quick=True))
    assert result["physics_dt_s"] == 0.001 and result["simulated_s"] == 2.0
    assert result["fell"] is False
    assert result["sim_steps_per_s"] > 0 and result["step_only_steps_per_s"] > 0
    assert result["realtime_factor"] == pytest.approx(result["sim_steps_per_s"] * result["physics_dt_s"])
    assert result["pybullet_share_of_tick"] > 0
