"""The arm behind a small interface: `reset(q0, gripper) / step(refs) / period`.

`IdealArm` follows its reference exactly: fast and deterministic, for tests and `--arm ideal`.
An arm may also offer `sample(q_ref, gripper_ref)`: its measured state at a sample time whose
setpoint is q_ref (the runner otherwise uses the state the previous step left).
`--arm sim` is the MuJoCo PID simulator (runtime.sim.simulator), imported only when asked for,
so the controller runs (ideal) where MuJoCo is not installed.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from runtime.arm_state import ArmState

if TYPE_CHECKING:
    from kinematics.robot import RobotModel


class ArmUnavailable(Exception):
    """The requested arm cannot be built (e.g. the simulator is not installed)."""


class IdealArm:
    """An arm whose actual state is its reference, one controller period per step."""

    def __init__(self, robot: RobotModel) -> None:
        self._period = float(robot.controller_period)
        self._dof = robot.dof
        self._gripper = float(robot.gripper.max_opening)
        self._ticks = 0
        self._state = ArmState(0.0, tuple(robot.home), (0.0,) * self._dof, (0.0,) * self._dof,
                               self._gripper)

    @property
    def period(self) -> float:
        return self._period

    def reset(self, q0, gripper=None) -> ArmState:
        self._ticks = 0
        grip = self._gripper if gripper is None else float(gripper)
        self._state = ArmState(0.0, tuple(float(v) for v in q0), (0.0,) * self._dof,
                               (0.0,) * self._dof, grip)
        return self._state

    def sample(self, q_ref, gripper_ref) -> ArmState:
        """The arm as measured at this sample: exactly at the reference (it is ideal)."""
        return ArmState(self._ticks * self._period, tuple(float(v) for v in q_ref),
                        self._state.qd, self._state.torque, float(gripper_ref))

    def step(self, q_ref, qd_ref, qdd_ref, gripper_ref) -> ArmState:
        self._ticks += 1
        self._state = ArmState(self._ticks * self._period, tuple(float(v) for v in q_ref),
                               tuple(float(v) for v in qd_ref), (0.0,) * self._dof,
                               float(gripper_ref))
        return self._state


def simulator_available() -> bool:
    import importlib.util

    try:
        return importlib.util.find_spec("runtime.sim.simulator") is not None
    except ImportError:
        return False


def make_arm(kind: str, robot: RobotModel):
    """`ideal` or `sim`; ArmUnavailable says why a `sim` cannot be had."""
    if kind == "ideal":
        return IdealArm(robot)
    if kind != "sim":
        raise ArmUnavailable(f"unknown arm `{kind}` (use sim or ideal)")
    try:
        from runtime.sim.simulator import ArmSimulator, SimOptions
    except Exception as exc:  # noqa: BLE001 - ImportError, or MuJoCo failing to load
        raise ArmUnavailable(f"the MuJoCo simulator (runtime.sim.simulator) cannot be loaded: "
                             f"{type(exc).__name__}: {exc}; use --arm ideal") from exc
    return ArmSimulator(robot, SimOptions())
