"""How close a configuration is to a singularity, for the checker's warnings.

In the task coordinates the language uses (x, y, z, pitch, roll), pitch = q2 + q3 + q4 and
roll = q5 are linear in the joints, so the Jacobian is block triangular and its determinant is
that of the tip position with respect to (q1, q2, q3) at fixed pitch: a2 · a3 · sin(q3) · r,
with r the tip's distance from the base axis. The arm is singular when the elbow is stretched
or folded (sin q3 = 0) or the tip is on the base axis (r = 0, the base angle is free).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .forward import _as_joints
from .robot import ArmGeometry


@dataclass(frozen=True)
class SingularityMeasure:
    elbow: np.ndarray  # (N,) |sin q3|: 0 stretched or folded, 1 at a right angle
    axis_distance: np.ndarray  # (N,) metres from the tip to the base axis
    manipulability: np.ndarray  # (N,) |det J| / (a2 · a3 · reach), in [0, 1]


def singularity_measure(geometry: ArmGeometry, q) -> SingularityMeasure:
    q = _as_joints(q)
    g = geometry
    q23 = q[:, 1] + q[:, 2]
    r = g.a1 + g.a2 * np.cos(q[:, 1]) + g.a3 * np.cos(q23) + g.d5 * np.cos(q23 + q[:, 3])
    elbow = np.abs(np.sin(q[:, 2]))
    distance = np.abs(r)
    return SingularityMeasure(elbow, distance, elbow * distance / (g.a1 + g.reach))


def elbow_and_axis(geometry: ArmGeometry, q) -> tuple[float, float]:
    """(elbow, axis_distance) of `singularity_measure` for one joint vector, in plain floats
    (the same operations in the same order; the checker asks this of every target)."""
    g = geometry
    q23 = q[1] + q[2]
    r = g.a1 + g.a2 * math.cos(q[1]) + g.a3 * math.cos(q23) + g.d5 * math.cos(q23 + q[3])
    return abs(math.sin(q[2])), abs(r)
