"""The MuJoCo model of a robot, built from its `RobotModel` (never a hand-kept copy).

Each joint i gets a body whose frame is DH frame i-1 turned by the joint: the body sits at the
previous link's Tz(d) Tx(a) Rx(alpha), then Rz(theta_offset), and its hinge turns about its own
z. So at joint angles q the body frames are exactly the DH chain that `kinematics.forward`
closes in form, and the `tool` site in the last body is the tool frame (x along the approach).

Per joint: the link's mass and inertia (given in DH frame i, moved into the body frame), armature
= rotor inertia · gear² (the motor's inertia seen at the joint), viscous damping, Coulomb friction
(`frictionloss`), the joint range, and one actuator that is the DC motor: its control is the
terminal voltage, saturated at the motor's supply, and its force is the torque-speed line
gear·η·(k_t/R)·(V − k_e·gear·q̇) (gain on ctrl, affine bias on the joint speed). MuJoCo evaluates
that line at every physics step, so the back-EMF acts inside the control period too, and the
`implicitfast` integrator treats its large damping implicitly.

Contacts are off: the planner keeps the arm inside its limits and the model has no obstacles.
"""

from __future__ import annotations

import copy
import functools
import math
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import numpy as np

#: Maps the last DH frame onto the tool frame (x along the approach axis); as kinematics.forward.
from kinematics.forward import DH_TO_TOOL
from kinematics.robot import LinkDynamics, Motor, PidGains, RobotModel

GRAVITY = 9.81  # m/s², standard gravity rounded as in the drive-train checks


def missing_dynamics_message(robot: RobotModel) -> str | None:
    """None when the robot can be simulated; else what its robot file must add."""
    missing = robot.missing_dynamics()
    if not missing:
        return None
    tables = ", ".join(f"[{key}]" for key in missing)
    return (f"robot '{robot.name}' ({robot.source}) has no simulation data: add {tables} to its "
            "robot file (masses and inertias, motor and gears, PID gains; see the built-in "
            "SCORBOT-ER V plus file for the keys)")


@dataclass(frozen=True)
class SimulatedJoint:
    """One joint's simulation tables, all present: what the simulator reads. (A robot file may
    leave them out, so a `Joint` holds them as optional; this is the checked form.)"""

    dynamics: LinkDynamics
    motor: Motor
    pid: PidGains


def simulated_joints(robot: RobotModel) -> tuple[SimulatedJoint, ...]:
    """Every joint's simulation tables; ValueError saying what the robot file must add when
    any is missing (`missing_dynamics_message`)."""
    out = []
    for joint in robot.joints:
        if joint.dynamics is None or joint.motor is None or joint.pid is None:
            raise ValueError(missing_dynamics_message(robot))
        out.append(SimulatedJoint(joint.dynamics, joint.motor, joint.pid))
    return tuple(out)


def _quat_mul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2)


def _qx(angle: float):
    return (math.cos(angle / 2), math.sin(angle / 2), 0.0, 0.0)


def _qz(angle: float):
    return (math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2))


def _mat_to_quat(m) -> tuple[float, float, float, float]:
    m = np.asarray(m, dtype=float)
    w = math.sqrt(max(0.0, 1.0 + m[0, 0] + m[1, 1] + m[2, 2])) / 2
    x = math.copysign(math.sqrt(max(0.0, 1.0 + m[0, 0] - m[1, 1] - m[2, 2])) / 2, m[2, 1] - m[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1.0 - m[0, 0] + m[1, 1] - m[2, 2])) / 2, m[0, 2] - m[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1.0 - m[0, 0] - m[1, 1] + m[2, 2])) / 2, m[1, 0] - m[0, 1])
    return (w, x, y, z)


def _rx(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _v(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def build_mjcf(robot: RobotModel, *, gravity: bool = True, physics_dt: float = 0.001) -> str:
    """The MJCF XML of the arm; raises ValueError naming what a robot without dynamics lacks."""
    tables = simulated_joints(robot)
    if not (physics_dt > 0 and math.isfinite(physics_dt)):
        raise ValueError(f"physics_dt must be a positive number of seconds, got {physics_dt!r}")
    g = -GRAVITY if gravity else 0.0
    # MuJoCo's friction loss is a soft constraint: below some speed it acts as a viscous drag.
    # The fastest stable constraint time constant (2 physics steps) makes it nearly Coulomb.
    friction_time = 2.0 * physics_dt
    lines = [
        f"<mujoco model={quoteattr(robot.name)}>",
        '  <compiler angle="radian" autolimits="true"/>',
        f'  <option timestep="{physics_dt!r}" gravity="0 0 {g!r}" integrator="implicitfast">',
        '    <flag contact="disable"/>',
        "  </option>",
        "  <default>",
        '    <geom type="capsule" size="0.02" contype="0" conaffinity="0" mass="0" rgba="0.9 0.5 0.1 1"/>',
        "  </default>",
        "  <worldbody>",
        '    <geom name="pedestal" type="cylinder" size="0.09 0.01" pos="0 0 0.01" rgba="0.3 0.3 0.3 1"/>',
    ]
    indent = "    "
    parent_pos = (0.0, 0.0, 0.0)
    parent_rot = (1.0, 0.0, 0.0, 0.0)
    for i, (joint, table) in enumerate(zip(robot.joints, tables)):
        dh, dyn = joint.dh, table.dynamics
        quat = _quat_mul(parent_rot, _qz(dh.theta_offset))
        lines.append(f'{indent}<body name="link{i + 1}" pos="{_v(parent_pos)}" quat="{_v(quat)}">')
        inner = indent + "  "
        lines.append(
            f'{inner}<joint name={quoteattr(joint.name)} type="hinge" axis="0 0 1" '
            f'range="{joint.lower!r} {joint.upper!r}" armature="{table.motor.armature!r}" '
            f'damping="{dyn.damping!r}" frictionloss="{dyn.friction!r}" '
            f'solreffriction="{friction_time!r} 1"/>')
        # DH frame i inside this body: translation (a, 0, d), rotation Rx(alpha)
        end = np.array([dh.a, 0.0, dh.d])
        com = end + _rx(dh.alpha) @ np.array(dyn.com)
        lines.append(f'{inner}<inertial pos="{_v(com)}" quat="{_v(_qx(dh.alpha))}" mass="{dyn.mass!r}" '
                     f'diaginertia="{_v(dyn.inertia)}"/>')
        if dh.d != 0:
            lines.append(f'{inner}<geom fromto="0 0 0 0 0 {dh.d!r}"/>')
        if dh.a != 0:
            lines.append(f'{inner}<geom fromto="0 0 {dh.d!r} {dh.a!r} 0 {dh.d!r}"/>')
        if i == robot.dof - 1:
            tool = _mat_to_quat(_rx(dh.alpha) @ DH_TO_TOOL)
            lines.append(f'{inner}<site name="tool" pos="{_v(end)}" quat="{_v(tool)}" size="0.01"/>')
        parent_pos = tuple(end)
        parent_rot = _qx(dh.alpha)
        indent = inner
    for i in reversed(range(robot.dof)):
        lines.append("    " + "  " * i + "</body>")
    lines.append("  </worldbody>")
    lines.append("  <actuator>")
    for joint, table in zip(robot.joints, tables):
        m = table.motor
        lines.append(
            f'    <general name={quoteattr(joint.name + "_motor")} joint={quoteattr(joint.name)} '
            f'gaintype="fixed" gainprm="{m.joint_torque_per_volt!r}" biastype="affine" '
            f'biasprm="0 0 {-m.joint_emf_damping!r}" ctrlrange="{-m.voltage!r} {m.voltage!r}"/>')
    lines.append("  </actuator>")
    lines.append("</mujoco>")
    return "\n".join(lines) + "\n"


def load_model(robot: RobotModel, *, gravity: bool = True, physics_dt: float = 0.001):
    """The compiled `mujoco.MjModel` of the arm: a copy of the one compiled from this XML before
    (a copy is the same model, array for array, at a fifth of the compile: every `simulate`
    builds its arm again, and MuJoCo's compiler was a tenth of a short run's time outside the
    physics). The copy is the caller's to change (the feedforward turns constraints off in its)."""
    return copy.deepcopy(_compiled(build_mjcf(robot, gravity=gravity, physics_dt=physics_dt)))


def compiled_model(robot: RobotModel, *, gravity: bool = True, physics_dt: float = 0.001,
                   constraints: bool = True):
    """The model compiled from this robot's MJCF before, itself (`load_model` copies it), for
    callers that only read it (mj_step, mj_inverse): shared by all of them, so never to be
    changed. `constraints=False`: the same model with MuJoCo's constraints turned off (what the
    feedforward's inverse dynamics needs), compiled once too. Looked up by the robot itself
    (a frozen dataclass: writing its MJCF again to find the model was a tenth of building an
    arm), by its MJCF text for a robot that cannot be hashed."""
    try:
        return _model_of(robot, bool(gravity), float(physics_dt), bool(constraints))
    except TypeError:  # unhashable: a field the robot file filled with a list
        return _model_of_xml(build_mjcf(robot, gravity=gravity, physics_dt=physics_dt), constraints)


@functools.lru_cache(maxsize=8)
def _model_of(robot: RobotModel, gravity: bool, physics_dt: float, constraints: bool):
    return _model_of_xml(build_mjcf(robot, gravity=gravity, physics_dt=physics_dt), constraints)


def _model_of_xml(xml: str, constraints: bool):
    return _compiled(xml) if constraints else _unconstrained(xml)


@functools.lru_cache(maxsize=8)
def _compiled(xml: str):
    """The model compiled from this MJCF text, kept to be copied or read, never changed."""
    import mujoco

    return mujoco.MjModel.from_xml_string(xml)


@functools.lru_cache(maxsize=8)
def _unconstrained(xml: str):
    """`_compiled(xml)` with constraints off (a copy), kept to be read, never changed."""
    import mujoco

    model = copy.deepcopy(_compiled(xml))
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    return model
