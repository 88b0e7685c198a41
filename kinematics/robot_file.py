"""Reading robot files (TOML) into a `RobotModel`, with errors that name file, key and expectation.

The file spells its units in every key (`_mm`, `_deg`, `_s`); this is the edge where they become
metres and radians. Every problem in a file is collected, so one run shows them all.
"""

from __future__ import annotations

import difflib
import functools
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from .robot import DH, Gripper, InPosition, Joint, LinkDynamics, Motor, PidGains, RobotModel

DEFAULT_ROBOT_FILE = "scorbot_er_vplus.toml"

#: Optional joint tables the simulation reads (masses, motors, gains).
RESERVED_JOINT_TABLES = ("dynamics", "motor", "pid")


@dataclass(frozen=True)
class RobotFileProblem:
    key: str
    message: str


class RobotFileError(Exception):
    """A robot file that cannot be used; `problems` lists every key that is wrong."""

    def __init__(self, path: str, problems: list[RobotFileProblem]):
        self.path = path
        self.problems = tuple(problems)
        super().__init__(self.render())

    def render(self) -> str:
        lines = [f"{self.path}: {p.key}: {p.message}" for p in self.problems]
        return "\n".join(lines)


class _Reader:
    """Typed access to a parsed TOML table that records problems instead of raising."""

    def __init__(self) -> None:
        self.problems: list[RobotFileProblem] = []

    def problem(self, key: str, message: str) -> None:
        self.problems.append(RobotFileProblem(key, message))

    def table(self, data: dict, key: str, where: str) -> dict:
        value = data.get(key)
        if not isinstance(value, dict):
            self._expected(value, f"{where}{key}", "a table")
            return {}
        return value

    def unknown_keys(self, data: dict, allowed: tuple[str, ...], where: str) -> None:
        for key in data:
            if key not in allowed:
                close = difflib.get_close_matches(key, allowed, n=1)
                hint = f" (did you mean '{close[0]}'?)" if close else ""
                self.problem(f"{where}{key}", f"unknown key{hint}")

    def number(self, data: dict, key: str, where: str, *, positive: bool = False,
               nonnegative: bool = False, default: float | None = None) -> float:
        full = f"{where}{key}"
        if key not in data and default is not None:
            return default
        value = data.get(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self._expected(value, full, "a number")
            return math.nan
        value = float(value)
        if not math.isfinite(value):
            self.problem(full, f"expected a finite number, found {value}")
        elif positive and value <= 0:
            self.problem(full, f"expected a number > 0, found {value:g}")
        elif nonnegative and value < 0:
            self.problem(full, f"expected a number >= 0, found {value:g}")
        return value

    def numbers(self, data: dict, key: str, where: str, length: int) -> tuple[float, ...]:
        full = f"{where}{key}"
        value = data.get(key)
        if not isinstance(value, list):
            self._expected(value, full, f"an array of {length} numbers")
            return (math.nan,) * length
        if len(value) != length:
            self.problem(full, f"expected an array of {length} numbers, found {len(value)}")
            return (math.nan,) * length
        out = []
        for i, item in enumerate(value):
            if isinstance(item, bool) or not isinstance(item, (int, float)):
                self._expected(item, f"{full}[{i}]", "a number")
                out.append(math.nan)
            elif not math.isfinite(item):
                self.problem(f"{full}[{i}]", f"expected a finite number, found {item}")
                out.append(math.nan)
            else:
                out.append(float(item))
        return tuple(out)

    def triple(self, data: dict, key: str, where: str) -> tuple[float, float, float]:
        """Three numbers (a point or principal values), NaN where one is missing or bad."""
        x, y, z = self.numbers(data, key, where, 3)
        return x, y, z

    def stages(self, data: dict, key: str, where: str) -> float:
        """A gear ratio: one number, or an array of stage ratios that multiply."""
        full = f"{where}{key}"
        value = data.get(key)
        if not isinstance(value, list):
            return self.number(data, key, where, positive=True)
        if not value:
            self.problem(full, "expected a number or a non-empty array of stage ratios, found []")
            return math.nan
        product = 1.0
        for i, item in enumerate(value):
            if isinstance(item, bool) or not isinstance(item, (int, float)):
                self._expected(item, f"{full}[{i}]", "a number")
                product = math.nan
            elif not math.isfinite(item) or item <= 0:
                self.problem(f"{full}[{i}]", f"expected a stage ratio > 0, found {item}")
                product = math.nan
            else:
                product *= float(item)
        return product

    def string(self, data: dict, key: str, where: str) -> str:
        value = data.get(key)
        if not isinstance(value, str) or not value:
            self._expected(value, f"{where}{key}", "a non-empty string")
            return "?"
        return value

    def _expected(self, value: Any, key: str, what: str) -> None:
        if value is None:
            self.problem(key, f"missing; expected {what}")
        else:
            self.problem(key, f"expected {what}, found {_toml_type(value)}")


def _toml_type(value: Any) -> str:
    names = {bool: "a boolean", int: "an integer", float: "a float", str: "a string",
             list: "an array", dict: "a table"}
    return names.get(type(value), type(value).__name__)


_TOP_KEYS = ("format", "name", "controller_period_s", "cartesian", "speed", "home", "gripper",
             "joints", "in_position")
_JOINT_KEYS = ("name", "d_mm", "a_mm", "alpha_deg", "theta_offset_deg", "limits_deg",
               "max_speed_deg_s", "max_accel_deg_s2") + RESERVED_JOINT_TABLES


_DYNAMICS_KEYS = ("mass_kg", "com_mm", "inertia_kg_m2", "damping_nm_s_per_rad", "friction_nm")
_MOTOR_KEYS = ("stall_torque_nm", "no_load_speed_rpm", "voltage_v", "gear_ratio", "efficiency",
               "rotor_inertia_kg_m2", "encoder_counts_per_deg")
_PID_KEYS = ("kp_v_per_rad", "ki_v_per_rad_s", "kd_v_s_per_rad", "derivative_filter_s",
             "integral_limit_v")


def _sub_table(r: _Reader, data: dict, key: str, where: str, allowed: tuple[str, ...]) -> dict | None:
    if key not in data:
        return None
    table = data[key]
    if not isinstance(table, dict):
        r.problem(f"{where}{key}", f"expected a table, found {_toml_type(table)}")
        return None
    r.unknown_keys(table, allowed, f"{where}{key}.")
    return table


def _dynamics(r: _Reader, data: dict, where: str) -> LinkDynamics | None:
    table = _sub_table(r, data, "dynamics", where, _DYNAMICS_KEYS)
    if table is None:
        return None
    w = f"{where}dynamics."
    mass = r.number(table, "mass_kg", w, positive=True)
    cx, cy, cz = r.triple(table, "com_mm", w)
    com = (cx / 1000.0, cy / 1000.0, cz / 1000.0)
    inertia = r.triple(table, "inertia_kg_m2", w)
    if all(math.isfinite(v) for v in inertia):
        if min(inertia) < 0:
            r.problem(f"{w}inertia_kg_m2", f"expected principal inertias >= 0, found {list(inertia)}")
        elif any(inertia[i] > inertia[(i + 1) % 3] + inertia[(i + 2) % 3] + 1e-12 for i in range(3)):
            r.problem(f"{w}inertia_kg_m2", "expected principal inertias of a rigid body (each at most "
                      f"the sum of the other two), found {list(inertia)}")
    return LinkDynamics(
        mass=mass, com=com, inertia=inertia,
        damping=r.number(table, "damping_nm_s_per_rad", w, nonnegative=True, default=0.0),
        friction=r.number(table, "friction_nm", w, nonnegative=True, default=0.0),
    )


def _motor(r: _Reader, data: dict, where: str) -> Motor | None:
    table = _sub_table(r, data, "motor", where, _MOTOR_KEYS)
    if table is None:
        return None
    w = f"{where}motor."
    efficiency = r.number(table, "efficiency", w, positive=True)
    if efficiency > 1:
        r.problem(f"{w}efficiency", f"expected a fraction in (0, 1], found {efficiency:g}")
    return Motor(
        stall_torque=r.number(table, "stall_torque_nm", w, positive=True),
        no_load_speed=r.number(table, "no_load_speed_rpm", w, positive=True) * math.pi / 30.0,
        voltage=r.number(table, "voltage_v", w, positive=True),
        gear_ratio=r.stages(table, "gear_ratio", w),
        efficiency=efficiency,
        rotor_inertia=r.number(table, "rotor_inertia_kg_m2", w, nonnegative=True),
        encoder_counts_per_rad=r.number(table, "encoder_counts_per_deg", w, positive=True) * 180.0 / math.pi,
    )


def _pid(r: _Reader, data: dict, where: str) -> PidGains | None:
    table = _sub_table(r, data, "pid", where, _PID_KEYS)
    if table is None:
        return None
    w = f"{where}pid."
    return PidGains(
        kp=r.number(table, "kp_v_per_rad", w, nonnegative=True),
        ki=r.number(table, "ki_v_per_rad_s", w, nonnegative=True, default=0.0),
        kd=r.number(table, "kd_v_s_per_rad", w, nonnegative=True, default=0.0),
        derivative_filter=r.number(table, "derivative_filter_s", w, nonnegative=True, default=0.0),
        integral_limit=r.number(table, "integral_limit_v", w, positive=True),
    )


def _joint(r: _Reader, data: Any, index: int) -> Joint:
    where = f"joints[{index}]."
    if not isinstance(data, dict):
        r.problem(f"joints[{index}]", f"expected a table, found {_toml_type(data)}")
        data = {}
    r.unknown_keys(data, _JOINT_KEYS, where)
    name = r.string(data, "name", where)
    dh = DH(
        d=r.number(data, "d_mm", where) / 1000.0,
        a=r.number(data, "a_mm", where) / 1000.0,
        alpha=math.radians(r.number(data, "alpha_deg", where)),
        theta_offset=math.radians(r.number(data, "theta_offset_deg", where, default=0.0)),
    )
    lower, upper = r.numbers(data, "limits_deg", where, 2)
    if lower >= upper:
        r.problem(f"{where}limits_deg", f"expected lower < upper, found [{lower:g}, {upper:g}]")
    return Joint(
        name=name,
        dh=dh,
        lower=math.radians(lower),
        upper=math.radians(upper),
        max_speed=math.radians(r.number(data, "max_speed_deg_s", where, positive=True)),
        max_accel=math.radians(r.number(data, "max_accel_deg_s2", where, positive=True)),
        dynamics=_dynamics(r, data, where),
        motor=_motor(r, data, where),
        pid=_pid(r, data, where),
    )


# The closed-form IK solves the vertical articulated 5-DOF family with a pitch-roll wrist.
# (joint index, field, required value in file units, file key)
_STRUCTURE = (
    (0, "alpha_deg", 90.0), (0, "theta_offset_deg", 0.0),
    (1, "d_mm", 0.0), (1, "alpha_deg", 0.0), (1, "theta_offset_deg", 0.0),
    (2, "d_mm", 0.0), (2, "alpha_deg", 0.0), (2, "theta_offset_deg", 0.0),
    (3, "d_mm", 0.0), (3, "a_mm", 0.0), (3, "alpha_deg", 90.0), (3, "theta_offset_deg", 90.0),
    (4, "a_mm", 0.0), (4, "alpha_deg", 0.0), (4, "theta_offset_deg", 0.0),
)


def _check_structure(r: _Reader, joints_data: list) -> None:
    for index, key, required in _STRUCTURE:
        data = joints_data[index] if isinstance(joints_data[index], dict) else {}
        value = data.get(key, 0.0 if key == "theta_offset_deg" else None)
        if isinstance(value, (int, float)) and not isinstance(value, bool) and value != required:
            r.problem(f"joints[{index}].{key}",
                      f"expected {required:g} for the 5-DOF vertical articulated arm that the "
                      f"closed-form inverse kinematics solves, found {value:g}")
    for index, key in ((1, "a_mm"), (2, "a_mm"), (4, "d_mm")):
        data = joints_data[index] if isinstance(joints_data[index], dict) else {}
        value = data.get(key)
        if isinstance(value, (int, float)) and not isinstance(value, bool) and value <= 0:
            r.problem(f"joints[{index}].{key}", f"expected a length > 0, found {value:g}")


def parse_robot(data: dict, source: str) -> RobotModel:
    """Validate a parsed robot file and build the model; raise `RobotFileError` listing problems."""
    r = _Reader()
    r.unknown_keys(data, _TOP_KEYS, "")
    if "format" in data and data["format"] != 1:
        r.problem("format", f"expected 1 (the only robot file format so far), found {data['format']!r}")
    name = r.string(data, "name", "")
    period = r.number(data, "controller_period_s", "", positive=True)

    cartesian = r.table(data, "cartesian", "")
    r.unknown_keys(cartesian, ("max_speed_mm_s",), "cartesian.")
    max_cart = r.number(cartesian, "max_speed_mm_s", "cartesian.", positive=True) / 1000.0

    speed = data.get("speed", {})
    if not isinstance(speed, dict):
        r.problem("speed", f"expected a table, found {_toml_type(speed)}")
        speed = {}
    r.unknown_keys(speed, ("default_percent",), "speed.")
    default_percent = r.number(speed, "default_percent", "speed.", positive=True, default=50.0)
    if default_percent > 100:
        r.problem("speed.default_percent", f"expected a percentage in (0, 100], found {default_percent:g}")

    gripper_data = r.table(data, "gripper", "")
    r.unknown_keys(gripper_data, ("max_opening_mm", "open_time_s", "close_time_s"), "gripper.")
    gripper = Gripper(
        max_opening=r.number(gripper_data, "max_opening_mm", "gripper.", positive=True) / 1000.0,
        open_time=r.number(gripper_data, "open_time_s", "gripper.", nonnegative=True),
        close_time=r.number(gripper_data, "close_time_s", "gripper.", nonnegative=True),
    )

    in_position = _in_position(r, data)

    joints_data = data.get("joints")
    joints: list[Joint] = []
    if not isinstance(joints_data, list):
        r._expected(joints_data, "joints", "an array of 5 [[joints]] tables")
    elif len(joints_data) != 5:
        r.problem("joints", f"expected 5 [[joints]] tables (a 5-DOF arm), found {len(joints_data)}")
    else:
        joints = [_joint(r, item, i) for i, item in enumerate(joints_data)]
        _check_structure(r, joints_data)

    home_data = r.table(data, "home", "")
    r.unknown_keys(home_data, ("joints_deg",), "home.")
    home_deg = r.numbers(home_data, "joints_deg", "home.", 5)
    home = tuple(math.radians(v) for v in home_deg)
    if joints and not r.problems:
        for i, (q, j) in enumerate(zip(home, joints)):
            if not j.lower <= q <= j.upper:
                r.problem(f"home.joints_deg[{i}]",
                          f"expected a value inside joint '{j.name}' limits "
                          f"[{math.degrees(j.lower):g}, {math.degrees(j.upper):g}], "
                          f"found {home_deg[i]:g}")

    if r.problems:
        raise RobotFileError(source, r.problems)
    return RobotModel(
        name=name,
        joints=tuple(joints),
        home=home,
        gripper=gripper,
        max_cartesian_speed=max_cart,
        default_speed_percent=default_percent,
        controller_period=period,
        source=source,
        in_position=in_position,
    )


def _in_position(r: _Reader, data: dict) -> InPosition:
    """[in_position] band_mm, timeout_s: when a FINE stop is reached (optional: 0.5 mm, 2 s)."""
    table = data.get("in_position", {})
    if not isinstance(table, dict):
        r.problem("in_position", f"expected a table, found {_toml_type(table)}")
        return InPosition()
    r.unknown_keys(table, ("band_mm", "timeout_s"), "in_position.")
    band = r.number(table, "band_mm", "in_position.", positive=True, default=0.5) / 1000.0
    timeout = r.number(table, "timeout_s", "in_position.", positive=True, default=2.0)
    return InPosition(band, timeout)


def load_robot(path: str | Path | None = None) -> RobotModel:
    """Load a robot file, or the built-in SCORBOT-ER V plus when `path` is None."""
    if path is None:
        text = resources.files("kinematics").joinpath("data").joinpath(DEFAULT_ROBOT_FILE).read_text("utf-8")
        return parse_robot(tomllib.loads(text), f"<built-in {DEFAULT_ROBOT_FILE}>")
    source = str(path)
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise RobotFileError(source, [RobotFileProblem("(file)", f"cannot read: {exc.strerror}")]) from None
    try:
        data = tomllib.loads(raw.decode("utf-8-sig"))
    except UnicodeDecodeError as exc:
        raise RobotFileError(source, [RobotFileProblem("(file)", f"not UTF-8 text (byte {exc.start})")]) from None
    except tomllib.TOMLDecodeError as exc:
        raise RobotFileError(source, [RobotFileProblem("(file)", f"not valid TOML: {exc}")]) from None
    return parse_robot(data, source)


@functools.cache
def default_robot() -> RobotModel:
    """The built-in SCORBOT-ER V plus, parsed once per process (models are immutable)."""
    return load_robot(None)
