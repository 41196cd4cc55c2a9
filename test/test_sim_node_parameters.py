"""robot_sim's parameter table and sensor settings, without ROS: defaults, ranges, and a bad bias refused."""

import pytest

from hoap3_walk.sim.node_parameters import (
    ROBOT_SIM_PARAMETERS,
    SENSOR_PARAMETERS,
    apply_sensor_parameter,
    sensor_problem,
    sim_config,
)
from hoap3_walk.sim.robot import SimConfig

DEFAULTS = {spec.name: spec.default for spec in ROBOT_SIM_PARAMETERS}


def test_every_parameter_has_a_description_and_numbers_a_range_holding_their_default():
    names = [spec.name for spec in ROBOT_SIM_PARAMETERS]
    assert len(names) == len(set(names))
    for spec in ROBOT_SIM_PARAMETERS:
        assert spec.description
        if isinstance(spec.default, (int, float)) and not isinstance(spec.default, bool):
            assert spec.low is not None and spec.low <= spec.default <= spec.high, spec.name
    # writable: what takes effect while running; the rest is fixed at start-up
    writable = {spec.name for spec in ROBOT_SIM_PARAMETERS if not spec.read_only}
    assert writable == {"realtime_factor", *SENSOR_PARAMETERS}


def test_the_defaults_make_the_simulators_defaults():
    assert sim_config(DEFAULTS) == SimConfig()


def test_each_sensor_parameter_changes_its_setting_only():
    base = sim_config(DEFAULTS)
    noisier = apply_sensor_parameter(base, "imu.gyro_noise_std", 0.02)
    assert noisier.imu_noise.gyro_std == 0.02 and noisier.imu_noise.accel_std == base.imu_noise.accel_std
    biased = apply_sensor_parameter(base, "imu.accel_bias", [0.1, 0.0, -0.2])
    assert biased.imu_noise.accel_bias == (0.1, 0.0, -0.2) and biased.imu_noise.gyro_bias == (0.0, 0.0, 0.0)
    assert apply_sensor_parameter(base, "fsr_noise_std", 0.5).fsr_noise_std == 0.5
    assert apply_sensor_parameter(base, "seed", 7).seed == 7
    assert base == SimConfig()  # unchanged: each call returns a new config


@pytest.mark.parametrize("bias", [[], [0.1], [0.0, 0.0, 0.0, 0.0]])
def test_a_bias_not_of_three_values_is_refused_with_the_reason(bias):
    assert sensor_problem("imu.gyro_bias", bias) == f"parameter imu.gyro_bias needs 3 values, got {len(bias)}"
    with pytest.raises(ValueError, match="needs 3 values"):
        apply_sensor_parameter(SimConfig(), "imu.gyro_bias", bias)
    with pytest.raises(ValueError, match="needs 3 values"):
        sim_config({**DEFAULTS, "imu.gyro_bias": bias})


def test_a_parameter_that_is_not_a_sensors_is_refused():
    assert sensor_problem("realtime_factor", 2.0) is None
    with pytest.raises(ValueError, match="not a sensor parameter"):
        apply_sensor_parameter(SimConfig(), "realtime_factor", 2.0)
