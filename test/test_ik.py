"""Closed-form leg IK: FK(IK(T)) = T on reachable targets, typed failures on unreachable ones, bad input."""

import math

import numpy as np
import pytest
from hypothesis import assume, event, example, given, settings
from hypothesis import strategies as st

from hoap3_walk.ik import (
    LIMIT_TOL,
    FailureKind,
    IkFailure,
    LegGeometry,
    LegIk,
    LegSolution,
    leg_fk,
    leg_ik,
    solve_leg,
    solve_legs,
)
from hoap3_walk.model.kinematics import RobotModel
from hoap3_walk.model.urdf import parse_urdf
from hoap3_walk.resources import urdf_path

DEG = math.pi / 180.0
POS_TOL = 1e-9  # m
ROT_TOL = 1e-9  # rad
THIGH = SHIN = 0.105
SOLE = 0.040


def rot_err(r1: np.ndarray, r2: np.ndarray) -> float:
    """Angle (rad) of r1ᵀ r2, well conditioned near zero (unlike acos of the trace)."""
    return 2.0 * math.asin(min(1.0, float(np.linalg.norm(r1 - r2)) / (2.0 * math.sqrt(2.0))))


def pose_err(t1: np.ndarray, t2: np.ndarray) -> tuple[float, float]:
    return float(np.linalg.norm(t1[:3, 3] - t2[:3, 3])), rot_err(t1[:3, :3], t2[:3, :3])


def rot_x(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def pose(rotation: np.ndarray, position) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = rotation
    t[:3, 3] = position
    return t


def hip(side: str) -> np.ndarray:
    return np.array([0.0, 0.039 if side == "l" else -0.039, 0.0])


def ankle_distance(side: str, target: np.ndarray) -> float:
    """Hip-centre to ankle-centre distance (m), computed from the target independently of the solver."""
    ankle = target[:3, 3] + target[:3, :3] @ np.array([0.0, 0.0, SOLE])
    return float(np.linalg.norm(ankle - hip(side)))


def well_conditioned(side: str, q: np.ndarray) -> bool:
    """Joint angles are unique and stable here: knee not near straight, hip off the ankle roll axis."""
    ankle = leg_fk(side, q, frame="ankle")
    v = ankle[:3, :3].T @ (hip(side) - ankle[:3, 3])
    return q[3] > 1e-3 and math.hypot(v[1], v[2]) > 1e-3


SIDE = st.sampled_from(["l", "r"])


@st.composite
def configuration(draw, margin: float = 0.0, knee_inside: bool = False):
    """A side and six angles (rad) within the limits widened by `margin` (knee kept inside if asked)."""
    side = draw(SIDE)
    ik = leg_ik(side)
    q = []
    for i, (lo, hi) in enumerate(zip(ik.lower, ik.upper, strict=True)):
        extra = 0.0 if (knee_inside and i == 3) else margin
        q.append(draw(st.floats(lo - extra, hi + extra, allow_nan=False)))
    return side, np.array(q)


# ---- geometry ----------------------------------------------------------------------------------


def test_geometry_read_from_the_urdf():
    right = LegGeometry.from_urdf(urdf_path(), "r")
    left = LegGeometry.from_urdf(urdf_path(), "l")
    assert right.hip == pytest.approx((0.0, -0.039, 0.0), abs=1e-12)
    assert left.hip == pytest.approx((0.0, 0.039, 0.0), abs=1e-12)
    for g in (left, right):
        assert (g.thigh, g.shin, g.sole) == pytest.approx((THIGH, SHIN, SOLE), abs=1e-12)
        assert g.max_reach == pytest.approx(0.21)
    expected_right = [(-90, 30), (-30, 20), (-81, 70), (0, 129), (-60, 60), (-24, 24)]
    expected_left = [(-30, 90), (-20, 30), (-81, 70), (0, 129), (-60, 60), (-24, 24)]
    for g, expected in ((right, expected_right), (left, expected_left)):
        got = np.array([g.lower, g.upper]).T / DEG
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-6)
    assert right.joint_names == ("r_hip_yaw", "r_hip_roll", "r_hip_pitch", "r_knee", "r_ankle_pitch", "r_ankle_roll")


@pytest.mark.parametrize(
    ("old", "new", "reason"),
    [
        ('<joint name="r_knee" type="revolute">', '<joint name="r_knee_x" type="revolute">', "no joint r_knee"),
        (
            '<axis xyz="1 0 0"/>\n    <limit lower="-0.523598776" upper="0.349065850"',
            '<axis xyz="0 1 0"/>\n    <limit lower="-0.523598776" upper="0.349065850"',
            "r_hip_roll: axis",
        ),
        ('<origin xyz="0 0 -0.105" rpy="0 0 0"/>', '<origin xyz="0 0 -0.105" rpy="0.1 0 0"/>', "origin is rotated"),
        ('<origin xyz="0 0 -0.105" rpy="0 0 0"/>', '<origin xyz="0.01 0 -0.105" rpy="0 0 0"/>', "straight down"),
        (
            '<limit lower="0.000000000" upper="2.251474735"',
            '<limit lower="-0.1" upper="2.251474735"',
            "one knee branch",
        ),
    ],
)
def test_geometry_refuses_a_leg_of_another_shape(old, new, reason):
    text = urdf_path().read_text()
    assert old in text
    with pytest.raises(ValueError, match=reason):
        LegGeometry.from_urdf(parse_urdf(text.replace(old, new, 1)), "r")


def test_bad_side_is_refused():
    with pytest.raises(ValueError, match="side"):
        LegGeometry.from_urdf(urdf_path(), "x")
    with pytest.raises(ValueError, match="side"):
        solve_leg("x", np.eye(4))


# ---- forward kinematics --------------------------------------------------------------------------


def test_leg_fk_matches_the_model_fk():
    model = RobotModel.from_urdf(urdf_path())
    rng = np.random.default_rng(7)
    for side in "lr":
        ik = leg_ik(side)
        for q in rng.uniform(ik.lower, ik.upper, size=(20, 6)):
            angles = dict(zip(ik.joint_names, q, strict=True))
            for frame in ("sole", "ankle"):
                expected = model.link_pose(f"{side}_{frame}", angles)
                np.testing.assert_allclose(leg_fk(side, q, frame), expected, atol=1e-14)


def test_zero_pose_is_the_straight_leg():
    for side in "lr":
        np.testing.assert_allclose(leg_fk(side, np.zeros(6)), pose(np.eye(3), hip(side) - [0, 0, 0.25]), atol=1e-15)


# ---- reachable targets ------------------------------------------------------------------------------


def check_solution(side: str, target: np.ndarray, result) -> np.ndarray:
    """A returned solution must reach the target and respect every limit."""
    assert isinstance(result, LegSolution) and result.ok, getattr(result, "message", result)
    q = result.as_array()
    ik = leg_ik(side)
    assert np.all(np.isfinite(q))
    assert np.all(q >= ik.lower) and np.all(q <= ik.upper), q
    pos, rot = pose_err(leg_fk(side, q), target)
    assert pos <= POS_TOL and rot <= ROT_TOL, (pos, rot)
    return q


@settings(max_examples=400, deadline=None)
@given(configuration())
def test_fk_ik_fk_round_trip(sample):
    side, q_true = sample
    target = leg_fk(side, q_true)
    q = check_solution(side, target, solve_leg(side, target))
    if well_conditioned(side, q_true):
        np.testing.assert_allclose(q, q_true, rtol=0, atol=1e-9)
    batch = solve_legs(side, target[None])
    assert batch.ok[0] and batch.kind[0] == 0
    if well_conditioned(side, q_true):
        np.testing.assert_allclose(batch.q[0], q, rtol=0, atol=1e-9)
    else:  # near the straight knee math and numpy trig may pick different knees that both reach the target
        check_solution(side, target, batch.result(0))


@pytest.mark.parametrize("side", ["l", "r"])
def test_the_ankle_roll_at_its_limit_with_the_hip_near_the_roll_axis_solves(side):
    """Near the roll axis the roll is ill-conditioned: FK at the roll limit came back 3e-9 rad beyond it (found by
    hypothesis), and on the axis the free roll of 0 needed the hip roll beyond its limit; both must solve."""
    ik = leg_ik(side)
    rng = np.random.default_rng(11)
    knees = np.concatenate([1.04719755 + rng.uniform(-1e-8, 1e-8, 200), rng.uniform(0.9, 1.2, 200)])
    q_true = np.array([[0.0, 0.0, 1.0, k, ik.upper[4], roll] for k in knees for roll in (ik.lower[5], ik.upper[5])])
    targets = ik.fk_batch(q_true)
    for target in targets:
        check_solution(side, target, solve_leg(side, target))
    batch = ik.solve_batch(targets)
    assert batch.ok.all()
    for i in range(len(targets)):
        check_solution(side, targets[i], batch.result(i))


def test_many_random_configurations_round_trip_in_batch():
    rng = np.random.default_rng(3)
    for side in "lr":
        ik = leg_ik(side)
        q_true = rng.uniform(ik.lower, ik.upper, size=(20000, 6))
        targets = ik.fk_batch(q_true)
        batch = ik.solve_batch(targets)
        assert batch.ok.all()
        assert np.all(batch.q >= ik.lower) and np.all(batch.q <= ik.upper)
        reached = ik.fk_batch(batch.q)
        assert np.abs(reached[:, :3, 3] - targets[:, :3, 3]).max() <= POS_TOL
        rot = np.linalg.norm(reached[:, :3, :3] - targets[:, :3, :3], axis=(1, 2))
        assert rot.max() <= ROT_TOL
        stable = q_true[:, 3] > 1e-3  # the ankle-roll singularity has measure zero in a uniform sample
        assert np.abs(batch.q[stable] - q_true[stable]).max() <= 1e-9


@pytest.mark.parametrize("side", ["l", "r"])
def test_straight_leg_with_the_ankle_under_the_hip_solves_exactly(side):
    target = pose(np.eye(3), hip(side) - [0, 0, 0.25])
    q = check_solution(side, target, solve_leg(side, target))
    assert q.tolist() == [0.0] * 6


@pytest.mark.parametrize("side", ["l", "r"])
@pytest.mark.parametrize("which", ["lower", "upper"])
def test_straight_leg_at_the_pitch_limits_solves(side, which):
    """Straight knee and hip or ankle pitch exactly on a limit: the knee is ill-conditioned there."""
    ik = leg_ik(side)
    limits = ik.lower if which == "lower" else ik.upper
    for q_true in ([0, 0, limits[2], 0, 0, 0], [0, 0, 0, 0, limits[4], 0], [0.2, 0.1, limits[2], 0, limits[4], 0.1]):
        q_true = np.array(q_true, dtype=float)
        target = leg_fk(side, q_true)
        q = check_solution(side, target, solve_leg(side, target))
        np.testing.assert_allclose(q, q_true, rtol=0, atol=1e-9)
        assert solve_legs(side, target[None]).ok[0]


@pytest.mark.parametrize("side", ["l", "r"])
def test_hip_on_the_ankle_roll_axis_solves_without_nan(side):
    # knee/2 + ankle pitch = 90 deg puts the hip on the foot's x axis: the ankle roll is free there.
    for q_true in ([0, 0, -0.5, 100 * DEG, 40 * DEG, 0], [0.1, 0.05, -0.3, 100 * DEG, 40 * DEG, 0.2]):
        target = leg_fk(side, np.array(q_true))
        check_solution(side, target, solve_leg(side, target))
        batch = solve_legs(side, target[None])
        assert batch.ok[0] and np.all(np.isfinite(batch.q))
        pos, rot = pose_err(leg_fk(side, batch.q[0]), target)
        assert pos <= POS_TOL and rot <= ROT_TOL


def test_target_just_beyond_the_straight_leg_by_rounding_solves():
    target = pose(np.eye(3), hip("r") - [0, 0, 0.25 + 5e-13])
    q = check_solution("r", target, solve_leg("r", target))
    assert q[3] == 0.0


# ---- unreachable targets ----------------------------------------------------------------------------


@pytest.mark.parametrize("side", ["l", "r"])
def test_too_far_is_out_of_reach_by_the_right_distance(side):
    direction = np.array([0.3, -0.2, -1.0])
    direction /= np.linalg.norm(direction)
    target = pose(np.eye(3), hip(side) + 0.225 * direction - [0, 0, SOLE])
    result = solve_leg(side, target)
    assert isinstance(result, IkFailure) and not result.ok
    assert result.kind is FailureKind.OUT_OF_REACH
    assert result.amount == pytest.approx(0.015, abs=1e-12)
    assert result.distance_m == pytest.approx(0.015, abs=1e-12)
    assert "beyond" in result.message


@pytest.mark.parametrize("side", ["l", "r"])
def test_too_close_is_out_of_reach_and_names_the_knee(side):
    ik = leg_ik(side)
    target = pose(np.eye(3), hip(side) - [0, 0, 0.06 + SOLE])
    result = solve_leg(side, target)
    assert result.kind is FailureKind.OUT_OF_REACH and not result.ok
    d_min = math.sqrt(2 * THIGH**2 * (1 + math.cos(ik.upper[3])))
    assert result.amount == pytest.approx(d_min - 0.06, abs=1e-12)
    assert result.distance_m == pytest.approx(0.06 - d_min, abs=1e-12)
    assert result.joint == f"{side}_knee" and result.limit == ik.upper[3]
    assert result.value == pytest.approx(math.acos(0.06**2 / (2 * THIGH**2) - 1), abs=1e-9)  # D² = 2 L² (1 + cos knee)


@pytest.mark.parametrize("side", ["l", "r"])
def test_foot_rolled_beyond_the_ankle_roll_limit(side):
    # Straight leg under the hip, foot rolled 40 deg about x at the ankle: only the ankle can roll it.
    target = leg_fk(side, np.zeros(6), frame="ankle")
    target[:3, :3] = rot_x(40 * DEG)
    target[:3, 3] -= target[:3, :3] @ [0, 0, SOLE]
    result = solve_leg(side, target)
    assert result.kind is FailureKind.JOINT_LIMIT and not result.ok
    assert result.joint == f"{side}_ankle_roll"
    assert result.value == pytest.approx(40 * DEG, abs=1e-9)
    assert result.limit == pytest.approx(24 * DEG, abs=1e-9)
    assert result.amount == pytest.approx(16 * DEG, abs=1e-9)


@pytest.mark.parametrize(("side", "yaw", "limit"), [("r", 45, 30), ("l", -45, -30), ("r", -100, -90), ("l", 100, 90)])
def test_foot_turned_beyond_the_hip_yaw_limit(side, yaw, limit):
    target = pose(rot_z(yaw * DEG), hip(side) - [0.0, 0.0, 0.23])
    result = solve_leg(side, target)
    assert result.kind is FailureKind.JOINT_LIMIT
    assert result.joint == f"{side}_hip_yaw"
    assert result.value == pytest.approx(yaw * DEG, abs=1e-9)
    assert result.limit == pytest.approx(limit * DEG, abs=1e-9)
    assert result.amount == pytest.approx(abs(yaw - limit) * DEG, abs=1e-9)


# found by hypothesis in CI: hip and ankle pitch both exactly 0.4 rad past their upper limits, a tie
# that the scalar and the batch solver, rounding differently, broke towards different joints
TIED_EXCESS = ("l", np.array([0.0, 0.0, 1.221730476 + 0.4, 2.0, 1.047197551 + 0.4, 0.0]))


@settings(max_examples=300, deadline=None)
@given(configuration(margin=0.4, knee_inside=True))
@example(TIED_EXCESS)
def test_limit_violations_are_reported_never_solved(sample):
    """Angles sampled partly outside the limits: the one geometric solution is exactly the sample."""
    side, q_true = sample
    ik = leg_ik(side)
    assume(well_conditioned(side, q_true))
    outside = (q_true < ik.lower) | (q_true > ik.upper)
    # Keep clear of the limits by more than rounding, so that inside and outside are unambiguous.
    assume(np.all(np.minimum(np.abs(q_true - ik.lower), np.abs(q_true - ik.upper)) > 1e-6))
    target = leg_fk(side, q_true)
    result = solve_leg(side, target)
    batch = solve_legs(side, target[None])
    event("all inside" if not outside.any() else f"{outside.sum()} outside")
    if not outside.any():
        check_solution(side, target, result)
        assert batch.ok[0]
        return
    assert result.kind is FailureKind.JOINT_LIMIT and not result.ok
    assert {v.joint for v in result.violations} == {ik.joint_names[i] for i in np.flatnonzero(outside)}
    for v in result.violations:
        i = ik.joint_names.index(v.joint)
        assert v.value == pytest.approx(q_true[i], abs=1e-9)
        assert v.limit == (ik.lower[i] if q_true[i] < ik.lower[i] else ik.upper[i])
    assert result.amount == pytest.approx(max(v.excess for v in result.violations), abs=1e-12)
    np.testing.assert_allclose(result.q_beyond_limits, q_true, rtol=0, atol=1e-9)
    assert not batch.ok[0] and batch.kind[0] == FailureKind.JOINT_LIMIT
    assert batch.result(0).joint == result.joint
    assert batch.amount[0] == pytest.approx(result.amount, abs=1e-12)


def random_rotation(draw) -> np.ndarray:
    quaternion = np.array([draw(st.floats(-1, 1)) for _ in range(4)])
    assume(np.linalg.norm(quaternion) > 0.1)
    w, x, y, z = quaternion / np.linalg.norm(quaternion)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


@st.composite
def arbitrary_target(draw):
    """Random poses near the leg: anywhere, or around the FK of angles near and beyond the limits."""
    side = draw(SIDE)
    if draw(st.booleans()):
        position = hip(side) + np.array(
            [draw(st.floats(-0.2, 0.2)), draw(st.floats(-0.2, 0.2)), draw(st.floats(-0.32, 0.05))]
        )
        return side, pose(random_rotation(draw), position)
    ik = leg_ik(side)
    q = np.array([draw(st.floats(lo - 0.3, hi + 0.3)) for lo, hi in zip(ik.lower, ik.upper, strict=True)])
    target = leg_fk(side, q)
    # A small rigid perturbation moves targets across the reach and limit boundaries.
    angles = [draw(st.floats(-0.1, 0.1)) for _ in range(3)]
    target[:3, :3] = rot_z(angles[0]) @ rot_x(angles[1]) @ rot_y(angles[2]) @ target[:3, :3]
    target[:3, 3] += [draw(st.floats(-0.01, 0.01)) for _ in range(3)]
    return side, target


@settings(max_examples=500, deadline=None)
@given(arbitrary_target())
def test_any_target_is_solved_correctly_or_reported(sample):
    """Whatever the target: ok means FK(q) = T within limits; a failure is backed by the geometry."""
    side, target = sample
    ik = leg_ik(side)
    result = solve_leg(side, target)
    batch = solve_legs(side, target[None])
    assert bool(batch.ok[0]) == result.ok
    d = ankle_distance(side, target)
    event("solved" if result.ok else result.kind.name)
    if result.ok:
        check_solution(side, target, result)
        np.testing.assert_allclose(batch.q[0], result.q, rtol=0, atol=1e-9)
    elif result.kind is FailureKind.OUT_OF_REACH:
        assert batch.kind[0] == FailureKind.OUT_OF_REACH
        d_min = math.sqrt(2 * THIGH**2 * (1 + math.cos(ik.upper[3])))
        expected = d - 0.21 if d > 0.21 else d_min - d
        assert result.amount == pytest.approx(expected, abs=1e-12) and result.amount > 0
        assert batch.amount[0] == pytest.approx(result.amount, abs=1e-12)
    else:
        assert result.kind is FailureKind.JOINT_LIMIT and batch.kind[0] == FailureKind.JOINT_LIMIT
        # The reported angles are the geometric solution: they reach the target, and break the limits named.
        q = np.array(result.q_beyond_limits)
        pos, rot = pose_err(leg_fk(side, q), target)
        assert pos <= POS_TOL and rot <= ROT_TOL
        assert result.violations and result.amount > LIMIT_TOL
        for v in result.violations:
            i = ik.joint_names.index(v.joint)
            assert q[i] == v.value and not ik.lower[i] <= v.value <= ik.upper[i]


@pytest.mark.parametrize("side", ["l", "r"])
def test_hip_roll_at_ninety_degrees_is_a_limit_failure_with_consistent_angles(side):
    # Foot z along base y: the hip roll must be ±90 deg, where the hip yaw axis lines up with the pitch axis.
    sign = 1.0 if side == "l" else -1.0
    target = pose(
        np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]]) if side == "l" else np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]]),
        hip(side) + np.array([0, sign * 0.125, 0]),
    )
    for result in (solve_leg(side, target), solve_legs(side, target[None]).result(0)):
        assert result.kind is FailureKind.JOINT_LIMIT
        assert result.joint == f"{side}_hip_roll" and abs(result.value) == pytest.approx(math.pi / 2)
        pos, rot = pose_err(leg_fk(side, np.array(result.q_beyond_limits)), target)
        assert pos <= POS_TOL and rot <= ROT_TOL


def test_batch_mixes_solved_and_failed_rows():
    ik = leg_ik("l")
    good = ik.fk(np.array([0.1, 0.05, -0.4, 0.8, -0.4, -0.05]))
    far = pose(np.eye(3), hip("l") - [0, 0, 0.3])
    rolled = leg_fk("l", np.zeros(6))
    rolled[:3, :3] = rot_x(-50 * DEG)
    rolled[:3, 3] = leg_fk("l", np.zeros(6), "ankle")[:3, 3] - rolled[:3, :3] @ [0, 0, SOLE]
    batch = solve_legs("l", np.stack([good, far, rolled]))
    assert len(batch) == 3
    assert batch.ok.tolist() == [True, False, False]
    assert batch.kind.tolist() == [0, FailureKind.OUT_OF_REACH, FailureKind.JOINT_LIMIT]
    assert np.isnan(batch.q[1]).all()
    assert batch.result(0).ok and batch.result(1).kind is FailureKind.OUT_OF_REACH
    assert batch.result(2).joint == "l_ankle_roll" and batch.joint[2] == 5
    assert batch.distance_m[1] == pytest.approx(0.3 - SOLE - 0.21)
    assert len(solve_legs("l", np.zeros((0, 4, 4)))) == 0


# ---- bad input ----------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("target", "reason"),
    [
        (np.eye(3), "4x4"),
        (np.full((4, 4), np.nan), "NaN"),
        (pose(np.eye(3), [0, 0, np.inf]), "NaN or infinite"),
        (pose(2 * np.eye(3), [0, 0, -0.2]), "not a rotation"),
        (pose(np.diag([1.0, 1.0, -1.0]), [0, 0, -0.2]), "not a rotation"),
        (pose(np.eye(3) + 1e-6, [0, 0, -0.2]), "not a rotation"),
        (np.vstack([np.eye(4)[:3], [0, 0, 1, 1]]), "bottom row"),
        ([["a"] * 4] * 4, "numbers"),
    ],
)
def test_bad_targets_are_refused_with_a_reason(target, reason):
    with pytest.raises(ValueError, match=reason):
        solve_leg("r", target)
    if isinstance(target, np.ndarray) and target.shape == (4, 4):
        with pytest.raises(ValueError, match="pose 1"):
            solve_legs("r", np.stack([np.eye(4), np.asarray(target, dtype=float)]))


def test_bad_batch_shapes_and_fk_input_are_refused():
    with pytest.raises(ValueError, match=r"\(N, 4, 4\)"):
        solve_legs("r", np.eye(4))
    with pytest.raises(ValueError, match="shape"):
        leg_fk("r", np.zeros(5))
    with pytest.raises(ValueError, match="frame"):
        leg_fk("r", np.zeros(6), frame="knee")
    with pytest.raises(ValueError, match=r"\(N, 6\)"):
        leg_ik("r").fk_batch(np.zeros((3, 5)))


def test_solution_helpers():
    ik = LegIk.from_urdf(urdf_path(), "r")
    q_true = np.array([-0.2, -0.1, -0.5, 1.0, -0.5, 0.1])
    result = ik.solve(ik.fk(q_true))
    assert result.ok
    assert list(result.as_dict()) == list(ik.joint_names)
    np.testing.assert_allclose(result.as_array(), q_true, atol=1e-12)
