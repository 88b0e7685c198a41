"""The robot file's simulation tables: typed, in SI units, and validated like the rest."""

import math

import pytest

from kinematics import RobotFileError, default_robot, parse_robot

from simtest_support import default_data, robot_without_dynamics


def problems_of(data):
    with pytest.raises(RobotFileError) as info:
        parse_robot(data, "arm.toml")
    return [(p.key, p.message) for p in info.value.problems]


def test_default_robot_has_typed_dynamics_in_si_units():
    robot = default_robot()
    shoulder = robot.joints[1]
    assert shoulder.dynamics.mass == pytest.approx(2.25)
    assert shoulder.dynamics.com == pytest.approx((-0.101, 0.0, 0.0))
    assert shoulder.motor.no_load_speed == pytest.approx(6151 * math.pi / 30)
    assert shoulder.motor.gear_ratio == pytest.approx(127.1 * 4.0)
    assert shoulder.motor.encoder_counts_per_rad == pytest.approx(113.51 * 180 / math.pi)
    assert shoulder.pid.kp > 0 and shoulder.pid.integral_limit > 0
    assert robot.missing_dynamics() == ()
    assert sum(j.dynamics.mass for j in robot.joints) == pytest.approx(9.16)


def test_tables_are_optional():
    robot = robot_without_dynamics()
    assert all(j.dynamics is None and j.motor is None and j.pid is None for j in robot.joints)
    assert len(robot.missing_dynamics()) == 15


def test_bad_values_name_file_key_and_expectation():
    data = default_data()
    data["joints"][1]["motor"]["efficiency"] = 1.5
    data["joints"][2]["dynamics"]["mass_kg"] = -1.0
    data["joints"][3]["dynamics"]["inertia_kg_m2"] = [1.0, 0.1, 0.1]
    data["joints"][4]["pid"]["kp_v_per_rad"] = "stiff"
    data["joints"][0]["motor"]["gear_ratio"] = [127.1, 0]
    del data["joints"][0]["pid"]["integral_limit_v"]
    data["joints"][0]["dynamics"]["masss_kg"] = 1.0
    found = problems_of(data)
    assert ("joints[1].motor.efficiency", "expected a fraction in (0, 1], found 1.5") in found
    assert ("joints[2].dynamics.mass_kg", "expected a number > 0, found -1") in found
    assert any(k == "joints[3].dynamics.inertia_kg_m2" and "rigid body" in m for k, m in found)
    assert ("joints[4].pid.kp_v_per_rad", "expected a number, found a string") in found
    assert ("joints[0].motor.gear_ratio[1]", "expected a stage ratio > 0, found 0") in found
    assert ("joints[0].pid.integral_limit_v", "missing; expected a number") in found
    assert ("joints[0].dynamics.masss_kg", "unknown key (did you mean 'mass_kg'?)") in found


def test_table_of_the_wrong_type():
    data = default_data()
    data["joints"][0]["motor"] = 12
    assert ("joints[0].motor", "expected a table, found an integer") in problems_of(data)


def test_gear_ratio_as_one_number():
    data = default_data()
    data["joints"][0]["motor"]["gear_ratio"] = 600.0
    assert parse_robot(data, "arm.toml").joints[0].motor.gear_ratio == 600.0
