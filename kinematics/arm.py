"""`Arm`: one robot model with its solver, the entry point most callers need."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .failure import FailureKind, IKFailure
from .forward import Poses, forward, tip_positions
from .inverse import IKBatch, Solver, solve_batch
from .inverse_scalar import IKSolution, solve_one
from .orientation import OrientationProjection, project, rpy_matrices
from .robot import RobotModel
from .singularity import SingularityMeasure, singularity_measure


@dataclass(frozen=True)
class PoseSolution:
    """A six-value (roll, pitch, yaw) solve: the projection used and the joint solution."""

    solution: IKSolution
    pitch: float  # ACL pitch actually used
    roll: float
    residual: float  # radians between the requested orientation and the one reached

    @property
    def ok(self) -> bool:
        return self.solution.ok


@dataclass(frozen=True)
class Arm:
    model: RobotModel
    solver: Solver

    @classmethod
    def from_model(cls, model: RobotModel) -> "Arm":
        return cls(model, Solver.from_model(model))

    def forward(self, q) -> Poses:
        return forward(self.model.geometry, q)

    def tip(self, q) -> np.ndarray:
        return tip_positions(self.model.geometry, q)

    def solve(self, position, pitch: float, roll: float, seed=None) -> IKSolution:
        """One ACL-style pose (x, y, z in m; pitch, roll in rad); seed defaults to home."""
        seed = tuple(self.model.home if seed is None else seed)
        x, y, z = (float(v) for v in position)
        return solve_one(self.solver, x, y, z, float(pitch), float(roll), seed)

    def solve_batch(self, positions, pitch, roll, seed=None) -> IKBatch:
        return solve_batch(self.solver, positions, pitch, roll,
                           self.model.home if seed is None else seed)

    def project_rpy(self, positions, roll, pitch, yaw, seed_base=0.0) -> OrientationProjection:
        return project(positions, rpy_matrices(roll, pitch, yaw), seed_base)

    def solve_rpy(self, position, roll: float, pitch: float, yaw: float, seed=None,
                  tolerance: float | None = None) -> PoseSolution:
        """Solve a six-value pose. The orientation is projected onto what 5 DOF reach; with a
        `tolerance` (rad), a residual beyond it fails with ORIENTATION instead of projecting."""
        seed = tuple(self.model.home if seed is None else seed)
        values = (*position, roll, pitch, yaw)
        if not all(np.isfinite(values)):
            return PoseSolution(IKSolution(seed, -1, IKFailure(FailureKind.NON_FINITE)),
                                float("nan"), float("nan"), float("nan"))
        p = self.project_rpy(np.asarray(position, dtype=float), roll, pitch, yaw, seed[0])
        used_pitch, used_roll, residual = float(p.pitch[0]), float(p.roll[0]), float(p.residual[0])
        if tolerance is not None and residual > tolerance:
            failure = IKFailure(FailureKind.ORIENTATION, residual)
            return PoseSolution(IKSolution(seed, -1, failure), used_pitch, used_roll, residual)
        return PoseSolution(self.solve(position, used_pitch, used_roll, seed),
                            used_pitch, used_roll, residual)

    def singularity(self, q) -> SingularityMeasure:
        return singularity_measure(self.model.geometry, q)
