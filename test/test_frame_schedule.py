"""FrameSchedule: frames every interval of clock time, whatever the clock's update rate."""

import pytest

from hoap3_walk.realtime.frame_schedule import FrameSchedule


def frames_at(schedule: FrameSchedule, times: list[float]) -> list[float]:
    return [t for t in times if schedule.due(t)]


def test_a_frame_per_interval_on_a_faster_clock():
    schedule = FrameSchedule(0.01)
    updates = [k * 0.005 for k in range(201)]  # /clock at 200 Hz for 1 s
    frames = frames_at(schedule, updates)
    assert len(frames) == 101
    assert frames == pytest.approx([k * 0.01 for k in range(101)])


def test_a_slower_clock_runs_a_frame_per_update_without_bursts():
    schedule = FrameSchedule(0.01)
    assert frames_at(schedule, [0.0, 0.05, 0.1, 0.15]) == [0.0, 0.05, 0.1, 0.15]


def test_a_clock_that_goes_back_starts_again():
    schedule = FrameSchedule(0.01)
    assert frames_at(schedule, [5.0, 5.005, 5.01]) == [5.0, 5.01]
    assert schedule.due(0.2, went_back=True)
    assert not schedule.due(0.205) and schedule.due(0.21)
