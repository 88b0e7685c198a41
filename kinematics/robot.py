"""The robot description as immutable data, in SI units (metres, radians, seconds).

Everything in robolang reads the arm from a `RobotModel`; nothing hard-codes the SCORBOT.
The file format and its validation live in `robot_file.py`; this module only holds the data and
the derived quantities that several phases need.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping


@dataclass(frozen=True)
class DH:
    """One row of a standard Denavit-Hartenberg table: Rz(theta+offset) Tz(d) Tx(a) Rx(alpha)."""

    d: float
    a: float
    alpha: float
    theta_offset: float


@dataclass(frozen=True)
class Joint:
    name: str
    dh: DH
    lower: float
    upper: float
    max_speed: float
    max_accel: float
    #: Tables the simulation reads (masses, motors, gains); kept as given until that phase types them.
    extra: Mapping[str, object] = field(default_factory=lambda: MappingProxyType({}))


@dataclass(frozen=True)
class Gripper:
    max_opening: float
    open_time: float
    close_time: float


@dataclass(frozen=True)
class RobotModel:
    name: str
    joints: tuple[Joint, ...]
    home: tuple[float, ...]
    gripper: Gripper
    max_cartesian_speed: float
    default_speed_percent: float
    controller_period: float
    source: str = "<built-in>"

    @property
    def dof(self) -> int:
        return len(self.joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def lower(self) -> tuple[float, ...]:
        return tuple(j.lower for j in self.joints)

    @property
    def upper(self) -> tuple[float, ...]:
        return tuple(j.upper for j in self.joints)

    @property
    def max_speeds(self) -> tuple[float, ...]:
        return tuple(j.max_speed for j in self.joints)

    @property
    def max_accels(self) -> tuple[float, ...]:
        return tuple(j.max_accel for j in self.joints)

    @property
    def geometry(self) -> "ArmGeometry":
        return ArmGeometry.from_model(self)


@dataclass(frozen=True)
class ArmGeometry:
    """The five lengths of the vertical articulated 5-DOF family that the closed-form IK solves.

    d1: base height, a1: shoulder offset, a2: upper arm, a3: forearm, d5: wrist to tool tip.
    The robot file loader checks that the DH table has this structure before anyone asks.
    """

    d1: float
    a1: float
    a2: float
    a3: float
    d5: float

    @classmethod
    def from_model(cls, model: RobotModel) -> "ArmGeometry":
        j = model.joints
        return cls(d1=j[0].dh.d, a1=j[0].dh.a, a2=j[1].dh.a, a3=j[2].dh.a, d5=j[4].dh.d)

    @property
    def reach(self) -> float:
        """Largest distance from the shoulder axis to the tip (arm and tool stretched)."""
        return self.a2 + self.a3 + self.d5

    @property
    def wrist_reach_max(self) -> float:
        return self.a2 + self.a3

    @property
    def wrist_reach_min(self) -> float:
        return abs(self.a2 - self.a3)

