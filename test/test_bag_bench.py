"""`hoap3-walk bench record --quick`: the synthetic graph into a recorder process, and its JSON keys."""

import argparse

import pytest

from hoap3_walk.bench import record

pytestmark = pytest.mark.ros


def test_quick_record_benchmark_reports_every_topic():
    result = record.run(argparse.Namespace(quick=True, record_duration=None))
    assert result["graph"] == "synthetic"
    assert set(result["topics"]) == set(record.NOMINAL_HZ)
    for topic, figures in result["topics"].items():
        assert figures["published"] > 0, topic
        assert 0 < figures["recorded"] <= figures["published"], topic
    assert result["lost"] == sum(f["published"] - f["recorded"] for f in result["topics"].values())
    assert result["bytes_per_s"] > 0 and result["file_bytes"] > 0
    assert 0 < result["recorder_cpu_fraction"] < 2.0  # at most both cores of this machine
    assert result["tf_messages"] >= result["topics"]["/joint_states"]["recorded"]
    assert result["robot_description_recorded"]
    assert result["duration_s"] >= 5.0
