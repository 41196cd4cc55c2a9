"""The numpy model against pybullet: link poses and whole-body CoM over random configurations."""

import math

import numpy as np
import pybullet
import pytest
import yourdfpy

from hoap3_walk.model.joints import (
    JOINT_NAMES,
    NUM_JOINTS,
    angles_to_encoder,
    encoder_to_angles,
    joint_limits,
    joint_table,
    quantize,
)
from hoap3_walk.model.kinematics import RobotModel
from hoap3_walk.model.urdf import UrdfError, load_urdf, parse_urdf
from hoap3_walk.resources import urdf_path


@pytest.fixture(scope="module")
def model():
    return RobotModel.from_urdf(urdf_path())


@pytest.fixture(scope="module")
def bullet():
    client = pybullet.connect(pybullet.DIRECT)
    body = pybullet.loadURDF(
        str(urdf_path()), useFixedBase=True, flags=pybullet.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client
    )
    yield client, body
    pybullet.disconnect(client)


def pose_matrix(position, orientation):
    transform = np.eye(4)
    transform[:3, :3] = np.array(pybullet.getMatrixFromQuaternion(orientation)).reshape(3, 3)
    transform[:3, 3] = position
    return transform


def test_urdf_parses_with_an_independent_parser_and_has_the_hoap3_joints():
    robot = yourdfpy.URDF.load(str(urdf_path()), load_meshes=False)
    revolute = [j.name for j in robot.robot.joints if j.type == "revolute"]
    assert sorted(revolute) == sorted(JOINT_NAMES)
    frames = {link.name for link in robot.robot.links}
    assert {"base_link", "torso", "l_ankle", "r_ankle", "l_sole", "r_sole", "imu_link"} <= frames
    assert sum(1 for f in frames if "_fsr_" in f) == 8
    mass = sum(link.inertial.mass for link in robot.robot.links if link.inertial is not None)
    assert mass == pytest.approx(8.8, rel=0.03)


def test_joint_limits_are_the_manuals_minus_one_degree():
    table = {j.name: j for j in joint_table(urdf_path())}
    assert math.degrees(table["r_hip_yaw"].lower) == pytest.approx(-90)
    assert math.degrees(table["l_hip_yaw"].upper) == pytest.approx(90)
    assert math.degrees(table["r_knee"].upper) == pytest.approx(129)
    assert math.degrees(table["l_ankle_roll"].lower) == pytest.approx(-24)
    assert table["r_knee"].effort == 4.5 and table["r_hip_pitch"].effort == 3.0


def test_joint_limits_are_the_tables_in_device_order():
    lower, upper = joint_limits(urdf_path())
    assert lower.shape == upper.shape == (NUM_JOINTS,) and np.all(lower < upper)
    knee = JOINT_NAMES.index("r_knee")
    assert math.degrees(upper[knee]) == pytest.approx(129)
    assert lower.tolist() == [j.lower for j in joint_table(urdf_path())]


def test_link_poses_and_com_match_pybullet_over_1000_random_configurations(model, bullet):
    client, body = bullet
    rng = np.random.default_rng(7)
    index = {pybullet.getJointInfo(body, i, client)[12].decode(): i for i in range(pybullet.getNumJoints(body, client))}
    joint_index = {
        pybullet.getJointInfo(body, i, client)[1].decode(): i for i in range(pybullet.getNumJoints(body, client))
    }
    table = joint_table(urdf_path())
    # A fixed base reports mass 0 in pybullet, so weigh pybullet's link CoM positions by the URDF masses.
    masses = dict(zip(model.link_names, model.masses, strict=True))
    base_inertial = pybullet.getDynamicsInfo(body, -1, client)
    inertial_in_base = pose_matrix(base_inertial[3], base_inertial[4])
    for _ in range(1000):
        q = {j.name: rng.uniform(j.lower, j.upper) for j in table}
        for name, value in q.items():
            pybullet.resetJointState(body, joint_index[name], value, physicsClientId=client)
        position, orientation = pybullet.getBasePositionAndOrientation(body, client)
        base = pose_matrix(position, orientation) @ np.linalg.inv(inertial_in_base)
        poses = model.link_poses(q, base)
        weighted = masses["base_link"] * np.array(position)
        for name, i in index.items():
            state = pybullet.getLinkState(body, i, computeForwardKinematics=True, physicsClientId=client)
            expected = pose_matrix(state[4], state[5])
            assert np.allclose(poses[name], expected, atol=1e-6), name
            if name.endswith("_sole"):  # one link alone, along its chain only (the walk odometry's)
                assert np.allclose(model.link_pose(name, q, base), expected, atol=1e-6), name
            weighted += masses[name] * np.array(state[0])
        bullet_com = weighted / sum(masses.values())
        assert np.allclose(model.centre_of_mass(q, base), bullet_com, atol=1e-6)


def test_encoder_conversion_round_trips_at_209_pulses_per_degree():
    angles = np.linspace(-1.0, 1.0, NUM_JOINTS)
    counts = angles_to_encoder(angles)
    assert np.all(counts == np.rint(counts))
    assert abs(angles_to_encoder(np.full(NUM_JOINTS, math.radians(1.0)))[3]) == 209
    assert np.allclose(encoder_to_angles(counts), angles, atol=math.radians(0.5 / 209))
    assert np.array_equal(quantize(quantize(angles)), quantize(angles))


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("<robot", "not valid XML"),
        ("<model/>", "not <robot>"),
        (
            '<robot><link name="a"/><joint name="j" type="revolute"><parent link="a"/>'
            '<child link="b"/></joint></robot>',
            "unknown link",
        ),
        ('<robot><link name="a"><inertial><mass value="nan"/></inertial></link></robot>', "finite"),
        ('<robot><link name="a"/><link name="b"/></robot>', "one tree"),
    ],
)
def test_malformed_urdf_is_refused_with_the_problem_named(text, problem):
    with pytest.raises(UrdfError, match=problem):
        parse_urdf(text, "bad.urdf")


def test_missing_urdf_file_names_the_file(tmp_path):
    with pytest.raises(UrdfError, match=r"nothere\.urdf: no such URDF file"):
        load_urdf(tmp_path / "nothere.urdf")


def test_leg_com_model_matches_the_full_tree(model):
    from hoap3_walk.model.com import LegComModel
    from hoap3_walk.model.joints import LEG_INDICES, stance_angles

    rest = stance_angles()
    fast = LegComModel(model, rest)
    rng = np.random.default_rng(3)
    table = joint_table(urdf_path())
    for _ in range(200):
        q = rest.copy()
        for side in ("l", "r"):
            for i in LEG_INDICES[side]:
                q[i] = rng.uniform(table[i].lower, table[i].upper)
        expected = model.centre_of_mass(dict(zip(JOINT_NAMES, q, strict=True)))
        got = fast.com_in_base(q[LEG_INDICES["l"]], q[LEG_INDICES["r"]])
        assert np.allclose(got, expected, atol=1e-9)
