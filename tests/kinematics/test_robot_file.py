"""The robot file: the default arm's values, and errors that name file, key and expectation."""

import math
import tomllib
from importlib import resources

import pytest

from kinematics import RobotFileError, default_robot, load_robot, parse_robot
from runtime.cli.main import main

DEFAULT_TEXT = resources.files("kinematics").joinpath("data").joinpath("scorbot_er_vplus.toml").read_text()


def default_data() -> dict:
    return tomllib.loads(DEFAULT_TEXT)


def problems_of(data: dict) -> list[tuple[str, str]]:
    with pytest.raises(RobotFileError) as info:
        parse_robot(data, "arm.toml")
    return [(p.key, p.message) for p in info.value.problems]


def test_default_robot_in_si_units():
    robot = default_robot()
    assert robot.name == "SCORBOT-ER V plus"
    assert robot.joint_names == ("base", "shoulder", "elbow", "wrist_pitch", "wrist_roll")
    g = robot.geometry
    assert (g.d1, g.a1, g.a2, g.a3, g.d5) == pytest.approx((0.349, 0.016, 0.221, 0.221, 0.145125))
    assert robot.joints[0].upper == pytest.approx(math.radians(155))
    assert robot.joints[1].lower == pytest.approx(math.radians(-35))
    assert robot.joints[0].max_speed == pytest.approx(math.radians(20))
    assert robot.max_cartesian_speed == pytest.approx(0.6)
    assert robot.controller_period == pytest.approx(0.01)
    assert robot.gripper.max_opening == pytest.approx(0.075)
    assert robot.home == pytest.approx(tuple(math.radians(v) for v in (0, 120.28, -95.02, -88.81, 0)))


def test_load_robot_from_a_file_gives_the_same_model(tmp_path):
    path = tmp_path / "arm.toml"
    path.write_text(DEFAULT_TEXT)
    robot = load_robot(path)
    assert robot.joints == default_robot().joints
    assert robot.source == str(path)


def test_missing_key():
    data = default_data()
    del data["joints"][2]["max_speed_deg_s"]
    assert ("joints[2].max_speed_deg_s", "missing; expected a number") in problems_of(data)


def test_wrong_type():
    data = default_data()
    data["controller_period_s"] = "10 ms"
    assert ("controller_period_s", "expected a number, found a string") in problems_of(data)


def test_wrong_length():
    data = default_data()
    data["home"]["joints_deg"] = [0, 90, -90]
    assert ("home.joints_deg", "expected an array of 5 numbers, found 3") in problems_of(data)


def test_wrong_joint_count():
    data = default_data()
    data["joints"] = data["joints"][:4]
    assert problems_of(data)[0][0] == "joints"


@pytest.mark.parametrize("value", [math.inf, -math.inf, math.nan])
def test_non_finite_values(value):
    data = default_data()
    data["joints"][0]["limits_deg"] = [-155.0, value]
    keys = [key for key, _ in problems_of(data)]
    assert "joints[0].limits_deg[1]" in keys


def test_non_positive_speed():
    data = default_data()
    data["joints"][1]["max_speed_deg_s"] = 0
    assert ("joints[1].max_speed_deg_s", "expected a number > 0, found 0") in problems_of(data)


def test_unknown_key_suggests_the_known_one():
    data = default_data()
    data["joints"][0]["max_sped_deg_s"] = 20
    assert ("joints[0].max_sped_deg_s", "unknown key (did you mean 'max_speed_deg_s'?)") in problems_of(data)


def test_structure_the_solver_cannot_handle_is_named():
    data = default_data()
    data["joints"][1]["d_mm"] = 5.0
    key, message = problems_of(data)[0]
    assert key == "joints[1].d_mm" and "closed-form inverse kinematics" in message


def test_home_outside_limits():
    data = default_data()
    data["home"]["joints_deg"] = [0, 150, -95, -88, 0]
    assert problems_of(data)[0][0] == "home.joints_deg[1]"


def test_every_problem_is_reported_at_once():
    data = default_data()
    data["name"] = 3
    del data["gripper"]["open_time_s"]
    assert len(problems_of(data)) == 2


def test_bad_toml_and_missing_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = [unclosed")
    with pytest.raises(RobotFileError, match="not valid TOML"):
        load_robot(bad)
    with pytest.raises(RobotFileError, match="cannot read"):
        load_robot(tmp_path / "missing.toml")
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(RobotFileError, match="not UTF-8"):
        load_robot(binary)


def test_cli_reports_bad_robot_file_without_traceback(tmp_path, capsys):
    bad = tmp_path / "arm.toml"
    bad.write_text(DEFAULT_TEXT.replace("max_speed_deg_s = 20.0", 'max_speed_deg_s = "fast"'))
    assert main(["--robot", str(bad), "fk", "0", "0", "0", "0", "0"]) == 2
    err = capsys.readouterr().err
    assert f"{bad}: joints[0].max_speed_deg_s: expected a number, found a string" in err
    assert "Traceback" not in err
