"""The command path's bookkeeping on explicit times: latency, queue depth, stall outcomes."""

import math

from hoap3_walk.hosts.measure import Counters, PostureFlow, stall_trial, ticks_lost


def test_latency_percentiles_and_bad_stamps_refused():
    flow = PostureFlow()
    for k in range(100):
        flow.on_posture(1_000_000_000 + k, 1_000_000_000 + k + (k + 1) * 10_000)  # 10 us ... 1 ms
    flow.on_posture(0, 5)  # no source stamp
    flow.on_posture(2_000, 1_000)  # received before it was sent
    summary = flow.summary()
    assert flow.refused == 2 and summary["postures_received"] == 102
    assert math.isclose(summary["posture_latency_p50_s"], 505e-6, rel_tol=1e-6)
    assert math.isclose(summary["posture_latency_max_s"], 1e-3)


def test_queue_depth_from_accepted_and_taken_counts():
    flow = PostureFlow()
    flow.on_taken(0.0, 0)  # before alignment: unknown, not counted
    for _ in range(3):
        flow.on_posture(1, 2)
    flow.on_accepted_count(10)  # 7 accepted before the probe heard any
    flow.on_taken(1.0, 5)  # 10 accepted, 6 taken: 4 queued
    flow.on_posture(1, 2)
    flow.on_taken(1.01, 9)  # 11 accepted, 10 taken
    flow.on_taken(1.02, 10)  # the queue ran empty
    assert flow.depth == [(1.0, 4), (1.01, 1), (1.02, 0)]
    assert flow.summary(since=1.005)["queue_depth_max"] == 1 and flow.summary()["queue_depth_min"] == 0
    assert flow.depth_series(1.0, 1.1, step=0.1) == [(1.0, 4)]


def test_a_stall_the_robot_rides_out_without_losing_a_tick():
    sim = {"sim_time": "10.0", "ticks": "10000", "ticks_applied": "9900", "ticks_late": "0", "fallen": "false"}
    interp = {"underruns": "1", "waits_for_postures": "2", "ticks_held": "0", "postures_late": "0"}
    before = Counters.of(sim, interp, steps=20, fallen=False)
    resumed = Counters.of({**sim, "sim_time": "10.03", "ticks": "10030", "ticks_applied": "9930"}, interp, 20, False)
    after = Counters.of(
        {**sim, "sim_time": "15.0", "ticks": "15000", "ticks_applied": "14900"},
        {**interp, "waits_for_postures": "3"},
        steps=26,
        fallen=False,
    )
    trial = stall_trial(0.5, before, resumed, after, depth_before=3)
    assert trial["ticks_lost"] == 0 and trial["resumed"] and not trial["fell"]
    assert trial["sim_time_during_stall_s"] == 0.03 and trial["waits_for_postures"] == 1 and trial["steps_after"] == 6
    fallen = Counters.of({**sim, "ticks": "16000", "ticks_applied": "15800", "fallen": "true"}, interp, 30, False)
    trial = stall_trial(2.0, before, resumed, fallen, depth_before=0)
    assert trial["fell"] and not trial["resumed"] and trial["ticks_lost"] == 100
    assert ticks_lost(before, before) == 0


def test_the_pacers_restarts_are_read_from_robot_sims_status_and_default_to_none():
    sim = {"sim_time": "10.0", "ticks": "10000", "pace_restarts": "2", "pace_lag_given_up_s": "0.870"}
    counters = Counters.of(sim, {}, steps=0, fallen=False)
    assert (counters.pace_restarts, counters.pace_lag_given_up) == (2, 0.87)
    older = Counters.of({"sim_time": "1.0"}, {}, steps=0, fallen=False)  # a robot_sim without them
    assert (older.pace_restarts, older.pace_lag_given_up) == (0, 0.0)
