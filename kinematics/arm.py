"""`Arm`: one robot model with its solver, the entry point most callers need."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .failure import FailureKind, IKFailure
from .forward import Poses, forward, tip_positions
from .inverse import IKBatch, Solver, solve_batch
from .inverse_scalar import IKSolution, solve_one
from .orientation import Orientation, OrientationProjection, project, rotation_angles
from .robot import RobotModel
from .singularity import SingularityMeasure, singularity_measure


@dataclass(frozen=True)
class PoseSolution:
    """A six-value (roll, pitch, yaw) solve: the projection used and the joint solution."""

    solution: IKSolution
    pitch: float  # ACL pitch actually used
    roll: float
    # radians between the requested orientation and the frame of the returned joints (measured by
    # forward kinematics); when the solve failed, the projection's (no joints were returned)
    residual: float
    position_error: float = 0.0  # m, tip of the returned joints to the requested position
    azimuth: float = 0.0  # the arm plane's azimuth used (on the base axis: from the frame)

    @property
    def ok(self) -> bool:
        return self.solution.ok


@dataclass(frozen=True)
class Arm:
    model: RobotModel
    solver: Solver
    # each pose's raw candidates, for `solve` from another seed (see inverse_scalar.solve_one)
    memo: dict = field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def from_model(cls, model: RobotModel) -> "Arm":
        return cls(model, Solver.from_model(model))

    def forward(self, q) -> Poses:
        return forward(self.model.geometry, q)

    def tip(self, q) -> np.ndarray:
        return tip_positions(self.model.geometry, q)

    def solve(self, position, pitch: float, roll: float, seed=None,
              axis_base: float | None = None) -> IKSolution:
        """One ACL-style pose (x, y, z in m; pitch, roll in rad); seed defaults to home.
        `axis_base`: the base angle if the tip is on the base axis (default: the seed's)."""
        seed = tuple(self.model.home if seed is None else seed)
        x, y, z = (float(v) for v in position)
        return solve_one(self.solver, x, y, z, float(pitch), float(roll), seed, axis_base, self.memo)

    def solve_batch(self, positions, pitch, roll, seed=None) -> IKBatch:
        return solve_batch(self.solver, positions, pitch, roll,
                           self.model.home if seed is None else seed)

    def project_rpy(self, positions, roll, pitch, yaw, seed_base=0.0) -> OrientationProjection:
        return project(positions, Orientation.from_rpy(roll, pitch, yaw).as_matrix(), seed_base)

    def solve_rpy(self, position, roll: float, pitch: float, yaw: float, seed=None,
                  tolerance: float | None = None) -> PoseSolution:
        """Solve a six-value pose. The orientation is projected onto what 5 DOF reach; with a
        `tolerance` (rad), a residual beyond it fails with ORIENTATION instead of projecting.

        On the base axis the position leaves the base angle free and the requested frame fixes
        it (the projection's azimuth). The residual returned is measured: forward kinematics of
        the returned joints against the request, so a wrong solve cannot report 0."""
        seed = tuple(self.model.home if seed is None else seed)
        values = (*position, roll, pitch, yaw)
        if not all(np.isfinite(values)):
            return PoseSolution(IKSolution(seed, -1, IKFailure(FailureKind.NON_FINITE)),
                                float("nan"), float("nan"), float("nan"), float("nan"))
        requested = Orientation.from_rpy(roll, pitch, yaw)
        p = project(np.asarray(position, dtype=float), requested.as_matrix(), seed[0])
        used_pitch, used_roll, residual = float(p.pitch[0]), float(p.roll[0]), float(p.residual[0])
        azimuth = float(p.azimuth[0])
        if tolerance is not None and residual > tolerance:
            failure = IKFailure(FailureKind.ORIENTATION, residual)
            return PoseSolution(IKSolution(seed, -1, failure), used_pitch, used_roll, residual,
                                azimuth=azimuth)
        solution = self.solve(position, used_pitch, used_roll, seed, azimuth)
        if not solution.ok:
            return PoseSolution(solution, used_pitch, used_roll, residual, azimuth=azimuth)
        measured, error = self.pose_error(solution.joints, position, requested)
        if tolerance is not None and measured > tolerance:
            failure = IKFailure(FailureKind.ORIENTATION, measured)
            solution = IKSolution(seed, -1, failure)
        return PoseSolution(solution, used_pitch, used_roll, measured, error, azimuth)

    def pose_error(self, joints, position, orientation: Orientation) -> tuple[float, float]:
        """(radians, metres) between the frame and tip of `joints` (forward kinematics) and a
        requested orientation and position: what a reported residual must be measured by."""
        reached = self.forward(joints)
        angle = float(rotation_angles(reached.rotations, orientation.as_matrix()[None])[0])
        return angle, float(np.linalg.norm(reached.positions[0] - np.asarray(position, dtype=float)))

    def singularity(self, q) -> SingularityMeasure:
        return singularity_measure(self.model.geometry, q)
