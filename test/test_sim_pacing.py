"""WallPacer: simulated time keeps level with the wall on average, stalls included."""

from __future__ import annotations

import pytest

from hoap3_walk.sim.pacing import WallPacer

STEP = 0.005  # s of simulated time per paced batch, as robot_sim steps
COST = 0.001  # s of wall time a batch takes to compute (5x realtime)


def run(
    pacer: WallPacer, batches: int, factor: float, stalls: dict[int, float], wall: float = 0.0, sim: float = 0.0
) -> tuple[float, float, list[float]]:
    """Drive the pacer on a made-up wall clock: each batch costs COST, batch k first stalls stalls[k] s."""
    sleeps = []
    for k in range(batches):
        wall += stalls.get(k, 0.0) + COST
        sim += STEP
        pause = pacer.sleep_for(sim, wall, factor)
        sleeps.append(pause)
        wall += pause
    return sim, wall, sleeps


def test_steady_pace_is_the_factor() -> None:
    for factor in (1.0, 2.0, 0.5):
        pacer = WallPacer()
        pacer.sleep_for(0.0, 0.0, factor)
        sim, wall, _ = run(pacer, 1000, factor, {})
        assert sim / wall == pytest.approx(factor, rel=1e-9)


def test_short_stalls_are_made_up() -> None:
    """Ten 40 ms stalls in 5 s: the sim runs unpaced after each one until it is level again."""
    pacer = WallPacer(max_lag=0.5)
    pacer.sleep_for(0.0, 0.0, 1.0)
    stalls = {k: 0.04 for k in range(50, 1000, 100)}
    sim, wall, sleeps = run(pacer, 1000, 1.0, stalls)
    assert sim / wall == pytest.approx(1.0, abs=1e-9)
    assert pacer.restarts == 0 and pacer.lag_given_up == 0.0
    assert sleeps[51] == 0.0  # straight after a stall: no sleep, catching up
    assert sleeps[99] == pytest.approx(STEP - COST)  # level again long before the next stall


def test_without_catching_up_the_stalls_would_be_lost() -> None:
    """The reason for the pacer: anchoring anew after each stall loses the stalls' time."""
    stalls = {k: 0.04 for k in range(50, 1000, 100)}
    pacer = WallPacer(max_lag=0.0)  # every lag rebases: the old behaviour
    pacer.sleep_for(0.0, 0.0, 1.0)
    sim, wall, _ = run(pacer, 1000, 1.0, stalls)
    assert wall - sim == pytest.approx(10 * (0.04 - (STEP - COST)))  # each stall lost but for one batch


def test_a_long_stall_starts_a_new_schedule_instead_of_a_burst() -> None:
    pacer = WallPacer(max_lag=0.5)
    pacer.sleep_for(0.0, 0.0, 1.0)
    sim, wall, sleeps = run(pacer, 200, 1.0, {100: 2.0})
    assert sleeps[101] == pytest.approx(STEP - COST)  # paced again at once
    assert wall - sim == pytest.approx(2.0, abs=STEP)  # the 2 s are not made up
    # and it says so: one restart, the lag it gave up (robot_sim's status)
    assert pacer.restarts == 1 and pacer.lag_given_up == pytest.approx(wall - sim, abs=STEP)


def test_unpaced_and_a_changed_factor() -> None:
    pacer = WallPacer()
    _, wall, sleeps = run(pacer, 100, 0.0, {})
    assert sleeps == [0.0] * 100
    # resuming at factor 1 continues from now, not from the start of the unpaced run
    sim, wall2, sleeps = run(pacer, 100, 1.0, {}, wall=wall, sim=0.5)
    assert (sim - 0.5) / (wall2 - wall) == pytest.approx(1.0, abs=0.01)
    assert sleeps[0] == 0.0 and sleeps[1] == pytest.approx(STEP - COST)
    # switching to 4x: a fresh schedule at the new factor
    sim2, wall3, sleeps = run(pacer, 100, 4.0, {}, wall=wall2, sim=sim)
    assert (sim2 - sim) / (wall3 - wall2) == pytest.approx(4.0, rel=0.02)
