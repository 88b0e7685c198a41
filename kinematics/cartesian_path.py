"""Tool paths for MOVES and MOVEC: position along a line or an arc, orientation by SLERP.

A path is parameterised by u in [0, 1]. Orientation is `scipy.spatial.transform.Slerp` between
the start and end frames; what the 5-DOF arm cannot follow of it is projected away later
(`orientation.project`) and the residual reported. `grid` picks the samples the path is checked
and timed on: spaced by length and by angle, so a long move or a large reorientation gets more
samples (a fixed step count, as in the paper's MOVES, misses both).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .arc import Arc
from .orientation import Orientation, rotation_angles


@dataclass(frozen=True)
class Resolution:
    """Sample spacing along a path: at most `length` metres and `angle` radians apart."""

    length: float = 0.001
    angle: float = math.radians(0.5)
    min_samples: int = 16
    max_samples: int = 20_000


PLAN_RESOLUTION = Resolution()


@dataclass(frozen=True)
class CartesianPath:
    start: np.ndarray  # (3,)
    end: np.ndarray  # (3,)
    start_rotation: np.ndarray  # (3, 3)
    end_rotation: np.ndarray  # (3, 3)
    arc: Arc | None = None  # None: a straight line

    @property
    def length(self) -> float:
        if self.arc is not None:
            return self.arc.length
        return float(np.linalg.norm(self.end - self.start))

    @property
    def angle(self) -> float:
        """Total reorientation (rad) between the start and end frames."""
        return float(rotation_angles(self.start_rotation[None], self.end_rotation[None])[0])

    def positions(self, u) -> np.ndarray:
        u = np.atleast_1d(np.asarray(u, dtype=float))
        if self.arc is not None:
            points = self.arc.point(u * self.arc.sweep)
            points[u >= 1.0] = self.end  # the target exactly
            return points
        points = self.start + u[:, None] * (self.end - self.start)
        points[u >= 1.0] = self.end
        return points

    @functools.cached_property
    def _slerp_terms(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """R0, R0 K, R0 K² and the angle of the turn R0ᵀ R1 = exp(angle K) (K: unit axis)."""
        r0 = self.start_rotation
        rel = r0.T @ self.end_rotation
        angle = self.angle
        if angle == 0.0:
            return r0, np.zeros((3, 3)), np.zeros((3, 3)), 0.0
        if angle < 3.0:  # the axis from the skew part, well conditioned away from a half turn
            axis = np.array([rel[2, 1] - rel[1, 2], rel[0, 2] - rel[2, 0], rel[1, 0] - rel[0, 1]])
        else:
            axis = Orientation.from_matrix(rel).as_rotvec()
        norm = np.linalg.norm(axis)
        if not norm > 0.0:  # a turn (1e-65 rad, say) below what the skew part can show: none
            return r0, np.zeros((3, 3)), np.zeros((3, 3)), 0.0
        kx, ky, kz = axis / norm
        k = np.array([[0.0, -kz, ky], [kz, 0.0, -kx], [-ky, kx, 0.0]])
        return r0, r0 @ k, r0 @ k @ k, angle

    def rotations(self, u) -> np.ndarray:
        """SLERP between the start and end frames, (N, 3, 3): R0 exp(u log(R0ᵀ R1)), scipy's
        `Slerp` in closed form (Rodrigues), cheap enough to evaluate at every setpoint."""
        u = np.clip(np.atleast_1d(np.asarray(u, dtype=float)), 0.0, 1.0)
        r0, r0k, r0k2, angle = self._slerp_terms
        if angle == 0.0:
            return np.broadcast_to(r0, (u.size, 3, 3)).copy()
        turn = u * angle
        return r0 + np.sin(turn)[:, None, None] * r0k + (1.0 - np.cos(turn))[:, None, None] * r0k2

    def grid(self, resolution: Resolution = PLAN_RESOLUTION) -> np.ndarray:
        """Sample parameters u (K,), 0 and 1 included, spaced by length and angle."""
        steps = max(self.length / resolution.length, self.angle / resolution.angle)
        if steps == 0.0:
            return np.array([0.0, 1.0])
        count = int(min(max(math.ceil(steps), resolution.min_samples), resolution.max_samples))
        return np.linspace(0.0, 1.0, count + 1)


def line(start, end, start_rotation, end_rotation) -> CartesianPath:
    return CartesianPath(np.asarray(start, dtype=float), np.asarray(end, dtype=float),
                         np.asarray(start_rotation, dtype=float), np.asarray(end_rotation, dtype=float))


def circular(arc: Arc, start_rotation, end_rotation) -> CartesianPath:
    return CartesianPath(np.asarray(arc.start, dtype=float), np.asarray(arc.end, dtype=float),
                         np.asarray(start_rotation, dtype=float), np.asarray(end_rotation, dtype=float),
                         arc)
