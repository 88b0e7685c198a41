"""The robot description as immutable data, in SI units (metres, radians, seconds).

Everything in robolang reads the arm from a `RobotModel`; nothing hard-codes the SCORBOT.
The file format and its validation live in `robot_file.py`; this module only holds the data and
the derived quantities that several phases need.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass


@dataclass(frozen=True)
class DH:
    """One row of a standard Denavit-Hartenberg table: Rz(theta+offset) Tz(d) Tx(a) Rx(alpha)."""

    d: float
    a: float
    alpha: float
    theta_offset: float


@dataclass(frozen=True)
class LinkDynamics:
    """The rigid link that joint i moves, in DH frame i (the frame at the link's far end, as in
    Corke's Robotics Toolbox): centre of mass (m), principal inertia about the centre of mass
    along frame i's axes (kg·m²), joint viscous damping (N·m·s/rad), Coulomb friction (N·m)."""

    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float]
    damping: float
    friction: float


@dataclass(frozen=True)
class Motor:
    """A DC motor with its gear train, as a straight torque-speed line at `voltage`.

    Only the line's two ends are needed: k_t/R = stall_torque/voltage and
    k_e = voltage/no_load_speed. The joint sees gear_ratio · efficiency · motor torque and the
    motor turns gear_ratio times faster than the joint.
    """

    stall_torque: float  # N·m at the motor shaft, at `voltage`
    no_load_speed: float  # rad/s at the motor shaft, at `voltage`
    voltage: float  # V, supply (the controller saturates at ±voltage)
    gear_ratio: float  # motor turns per joint turn (all stages multiplied)
    efficiency: float  # of the gear train, (0, 1]
    rotor_inertia: float  # kg·m², at the motor shaft
    encoder_counts_per_rad: float  # at the joint

    @property
    def torque_per_volt(self) -> float:
        """k_t / R at the motor shaft, N·m/V."""
        return self.stall_torque / self.voltage

    @property
    def back_emf(self) -> float:
        """k_e, V·s/rad at the motor shaft."""
        return self.voltage / self.no_load_speed

    @property
    def joint_torque_per_volt(self) -> float:
        """Joint torque per volt at standstill, N·m/V."""
        return self.gear_ratio * self.efficiency * self.torque_per_volt

    @property
    def joint_emf_damping(self) -> float:
        """Back-EMF damping seen at the joint, N·m·s/rad: joint torque lost per rad/s of speed."""
        return self.gear_ratio ** 2 * self.efficiency * self.torque_per_volt * self.back_emf

    @property
    def joint_stall_torque(self) -> float:
        return self.gear_ratio * self.efficiency * self.stall_torque

    @property
    def joint_no_load_speed(self) -> float:
        return self.no_load_speed / self.gear_ratio

    @property
    def armature(self) -> float:
        """Rotor inertia reflected to the joint, kg·m² (rotor_inertia · gear²)."""
        return self.rotor_inertia * self.gear_ratio ** 2

    def joint_torque(self, volts: float, joint_speed: float) -> float:
        """Joint torque for a terminal voltage at a joint speed (the torque-speed line)."""
        return self.joint_torque_per_volt * volts - self.joint_emf_damping * joint_speed

    def max_joint_torque(self, joint_speed: float) -> float:
        """The most torque the motor gives at this joint speed (full voltage in its direction)."""
        return self.joint_torque(self.voltage, joint_speed)


@dataclass(frozen=True)
class PidGains:
    """Discrete PID on the joint angle, output in volts (the motor's terminal voltage)."""

    kp: float  # V/rad
    ki: float  # V/(rad·s)
    kd: float  # V·s/rad, on the measurement
    derivative_filter: float  # s, time constant of the derivative's first-order filter
    integral_limit: float  # V, bound on the integral term


@dataclass(frozen=True)
class Joint:
    name: str
    dh: DH
    lower: float
    upper: float
    max_speed: float
    max_accel: float
    #: Simulation data (`[joints.dynamics]`, `[joints.motor]`, `[joints.pid]`); None when the
    #: robot file leaves them out: such a robot can be checked and dry-run, not simulated.
    dynamics: LinkDynamics | None = None
    motor: Motor | None = None
    pid: PidGains | None = None


@dataclass(frozen=True)
class Gripper:
    max_opening: float
    open_time: float
    close_time: float


@dataclass(frozen=True)
class InPosition:
    """When a FINE stop counts as reached: the tool tip within `band` (m) of the target, or
    `timeout` (s) passed (the run reports which)."""

    band: float = 0.0005
    timeout: float = 2.0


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
    in_position: InPosition = InPosition()

    @property
    def dof(self) -> int:
        return len(self.joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @functools.cached_property  # asked per move and sample: built once
    def lower(self) -> tuple[float, ...]:
        return tuple(j.lower for j in self.joints)

    @functools.cached_property  # asked per move and sample: built once
    def upper(self) -> tuple[float, ...]:
        return tuple(j.upper for j in self.joints)

    @functools.cached_property  # asked per move and sample: built once
    def max_speeds(self) -> tuple[float, ...]:
        return tuple(j.max_speed for j in self.joints)

    @functools.cached_property  # asked per move and sample: built once
    def max_accels(self) -> tuple[float, ...]:
        return tuple(j.max_accel for j in self.joints)

    def missing_dynamics(self) -> tuple[str, ...]:
        """The simulation tables this robot lacks, as robot-file keys (empty: it can be simulated)."""
        out = []
        for i, joint in enumerate(self.joints):
            for table in ("dynamics", "motor", "pid"):
                if getattr(joint, table) is None:
                    out.append(f"joints[{i}].{table}")
        return tuple(out)

    @functools.cached_property  # asked per target and sample: built once
    def geometry(self) -> "ArmGeometry":
        return ArmGeometry.from_model(self)

    @property
    def tool_length(self) -> float:
        """Distance from the wrist pitch axis to the tool centre point along the tool axis (m):
        the last joint's DH d (145.125 mm to the SCORBOT's gripper tip)."""
        return self.joints[-1].dh.d

    def with_tool(self, length: float) -> "RobotModel":
        """The same arm with another tool: its centre point `length` m from the wrist pitch
        axis along the tool axis (a program's `TOOL` line)."""
        from dataclasses import replace

        last = self.joints[-1]
        joints = self.joints[:-1] + (replace(last, dh=replace(last.dh, d=length)),)
        return replace(self, joints=joints)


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

