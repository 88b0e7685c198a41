"""Orientation for a 5-DOF arm: the roll-pitch-yaw convention and projection onto what it reaches.

Convention (the paper's delta, beta, gamma): a six-value target's orientation is the tool frame
R = Rz(yaw) · Ry(pitch) · Rx(roll), i.e. `Rotation.from_euler("xyz", [roll, pitch, yaw])`
(extrinsic x, y, z), with the tool frame of `forward.py`: x along the approach axis. So the tool
points straight down at pitch = +90 deg, and ACL's pitch (elevation) is the negated RPY pitch.

The arm reaches at a position p only the frames Rz(phi) · Ry(-P) · Rx(R) with phi the azimuth
of p: the tool axis stays in the vertical plane through the base axis and the tip. A general
request is projected onto that two-parameter set (the rotation nearest in angle) and the
leftover angle is reported; the caller decides whether to reject or accept within a tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .forward import fill_frames
from .inverse import AXIS_EPS


@dataclass(frozen=True, eq=False)
class Orientation:
    """Tool orientations, built from and read in either convention (like scipy's Rotation).

    The one place angles become frames and back. RPY is the six-value targets' roll, pitch, yaw
    (R = Rz(yaw) · Ry(pitch) · Rx(roll)); ACL is the five-value targets' pitch (elevation,
    = -RPY pitch) and roll in the vertical plane at azimuth `yaw` (R = Rz(azimuth) · Ry(-pitch) ·
    Rx(roll), also the frame forward kinematics gives for azimuth q1, pitch q2+q3+q4, roll q5).
    The conversion between the two for a frame a 5-DOF arm reaches is the exact identity
    rpy = (roll, -pitch, azimuth); only other frames need scipy (imported on use).

    Vectorised: the constructors take scalars or arrays (broadcast together); one orientation
    has a (3, 3) matrix, a batch (..., 3, 3). The readers return what scipy's do: `as_rpy`,
    `as_acl` and `as_rotvec` (3,) or (..., 3) arrays, `as_matrix` (3, 3) or (..., 3, 3) (read-only,
    not copied).
    """

    matrix: np.ndarray  # (..., 3, 3), read-only
    # the exact (roll, pitch, yaw) when built from angles, stacked only when read
    _rpy: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    @classmethod
    def from_rpy(cls, roll: ArrayLike, pitch: ArrayLike, yaw: ArrayLike) -> "Orientation":
        """Roll, pitch, yaw (radians) in this project's convention: scipy's extrinsic "xyz"."""
        roll_, pitch_, yaw_ = _angles(roll, pitch, yaw)
        return cls(_frames(yaw_, -pitch_, roll_), (roll_, pitch_, yaw_))

    @classmethod
    def from_acl(cls, pitch: ArrayLike, roll: ArrayLike, azimuth: ArrayLike) -> "Orientation":
        """ACL pitch and roll (radians) in the arm plane at `azimuth` (the base angle)."""
        pitch_, roll_, azimuth_ = _angles(pitch, roll, azimuth)
        return cls(_frames(azimuth_, pitch_, roll_), (roll_, -pitch_, azimuth_))

    @classmethod
    def from_matrix(cls, matrix: ArrayLike) -> "Orientation":
        m = np.array(matrix, dtype=float)
        if m.shape[-2:] != (3, 3):
            raise ValueError(f"expected rotation matrices of shape (..., 3, 3), got {m.shape}")
        return cls(_read_only(m))

    @property
    def single(self) -> bool:
        """One orientation (not a batch), like scipy's `Rotation.single`."""
        return self.matrix.ndim == 2

    def __len__(self) -> int:
        if self.single:
            raise TypeError("a single orientation has no len()")
        return int(self.matrix.shape[0])

    def as_matrix(self) -> np.ndarray:
        """(3, 3) or (..., 3, 3), read-only: copy it to change it."""
        return self.matrix

    def as_rpy(self) -> np.ndarray:
        """(roll, pitch, yaw) in radians, (3,) or (..., 3): exact when built from angles."""
        if self._rpy is not None:
            return _read_only(np.stack(self._rpy, axis=-1))
        from scipy.spatial.transform import Rotation

        return _read_only(Rotation.from_matrix(self.matrix.reshape(-1, 3, 3)).as_euler("xyz")
                          .reshape(self.matrix.shape[:-2] + (3,)))

    def as_acl(self) -> np.ndarray:
        """(pitch, roll, azimuth) of ACL, (3,) or (..., 3); exact for the frames a 5-DOF arm
        reaches when built from angles."""
        rpy = self.as_rpy()
        return _read_only(np.stack((-rpy[..., 1], rpy[..., 0], rpy[..., 2]), axis=-1))

    def as_rotvec(self) -> np.ndarray:
        """Rotation vectors (axis times angle, radians), (3,) or (..., 3), by scipy: well
        conditioned up to and including a half turn."""
        from scipy.spatial.transform import Rotation

        return _read_only(Rotation.from_matrix(self.matrix.reshape(-1, 3, 3)).as_rotvec()
                          .reshape(self.matrix.shape[:-2] + (3,)))

    def angle_to(self, other: "Orientation") -> np.ndarray:
        """Angles (rad) of the rotations from these frames to `other`'s (broadcast)."""
        return rotation_angles(self.matrix, other.matrix)


def _angles(a: ArrayLike, b: ArrayLike, c: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The angles as float arrays broadcast together, copied (kept for `as_rpy`: a caller's
    array changed later must not change them)."""
    a_, b_, c_ = np.broadcast_arrays(*(np.array(v, dtype=float) for v in (a, b, c)))
    return a_, b_, c_


def _frames(azimuth: np.ndarray, pitch: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """Rz(azimuth) · Ry(-pitch) · Rx(roll), (..., 3, 3)."""
    rot = np.empty(azimuth.shape + (3, 3))
    fill_frames(rot, np.cos(azimuth), np.sin(azimuth), np.cos(pitch), np.sin(pitch), np.cos(roll), np.sin(roll))
    return _read_only(rot)


def _read_only(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def rotation_angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle (rad) of the rotation between matrices a and b, accurate for tiny angles too."""
    # (aᵀ b)_ik summed as einsum("...ji,...jk->...ik") sums it, j = 0, 1, 2 in order: the same
    # floats. Few matrices: one broadcast product (a third of einsum's cost); many: one 1-D
    # operation per entry, since numpy's loops over an inner axis of 3 cost more than the sums.
    if a.size < 2304 and b.size < 2304:
        products = a[..., :, :, None] * b[..., :, None, :]
        rel = products[..., 0, :, :] + products[..., 1, :, :] + products[..., 2, :, :]

        def entry(i: int, k: int) -> np.ndarray:
            return rel[..., i, k]
    else:
        def entry(i: int, k: int) -> np.ndarray:
            return a[..., 0, i] * b[..., 0, k] + a[..., 1, i] * b[..., 1, k] + a[..., 2, i] * b[..., 2, k]
    sin = 0.5 * np.sqrt((entry(2, 1) - entry(1, 2)) ** 2 + (entry(0, 2) - entry(2, 0)) ** 2
                        + (entry(1, 0) - entry(0, 1)) ** 2)
    cos = 0.5 * (entry(0, 0) + entry(1, 1) + entry(2, 2) - 1.0)
    return np.arctan2(sin, cos)


@dataclass(frozen=True)
class OrientationProjection:
    """The reachable orientation nearest a request, as ACL pitch/roll plus the angle left over."""

    pitch: np.ndarray  # (N,) ACL pitch, radians
    roll: np.ndarray  # (N,)
    azimuth: np.ndarray  # (N,) the arm plane used
    residual: np.ndarray  # (N,) radians between requested and reachable


def project(positions, rotations, seed_base=0.0) -> OrientationProjection:
    """Nearest reachable orientation at each position (N, 3) for requested rotations (N, 3, 3).

    Closed form: a reachable frame must have its approach axis in the arm plane, and any rotation
    that moves the approach axis by an angle turns at least that far, so the nearest reachable
    frame is the request turned by the great-circle rotation that takes its approach axis onto
    its projection into the plane. The residual is the angle between axis and plane. An approach
    axis normal to the plane (90 deg off) is turned toward the horizontal direction of the tip.
    On the base axis the plane is free: it follows the requested tool axis, or, if that is
    vertical too, the seed's base angle.
    """
    positions = np.asarray(positions, dtype=float).reshape(-1, 3)
    rotations = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
    n = positions.shape[0]
    seed_base = np.broadcast_to(np.asarray(seed_base, dtype=float), (n,))
    x, y = positions[:, 0], positions[:, 1]
    approach = rotations[:, :, 0]
    on_axis = np.hypot(x, y) < AXIS_EPS
    vertical = np.hypot(approach[:, 0], approach[:, 1]) < 1e-12
    azimuth = np.where(on_axis, np.where(vertical, seed_base, np.arctan2(approach[:, 1], approach[:, 0])),
                       np.arctan2(y, x))
    ca, sa = np.cos(azimuth), np.sin(azimuth)
    # Rz(-azimuth) @ R turns the arm plane into the x-z plane; only its x (approach) and y
    # columns are needed: the approach fixes pitch and residual, the turned y axis the roll.
    ax = ca * rotations[:, 0, 0] + sa * rotations[:, 1, 0]
    ay = -sa * rotations[:, 0, 0] + ca * rotations[:, 1, 0]
    az = rotations[:, 2, 0]
    vx = ca * rotations[:, 0, 1] + sa * rotations[:, 1, 1]
    vy = -sa * rotations[:, 0, 1] + ca * rotations[:, 1, 1]
    vz = rotations[:, 2, 1]
    in_plane = np.hypot(ax, az)
    normal_to_plane = in_plane < 1e-15
    safe = np.where(normal_to_plane, 1.0, in_plane)
    # the approach axis projected into the plane, unit length: (tx, 0, tz) = (cos P, 0, sin P)
    tx = np.where(normal_to_plane, 1.0, ax / safe)
    tz = np.where(normal_to_plane, 0.0, az / safe)
    # Rodrigues with the unnormalised axis k = a x t: G v = c v + k x v + k (k.v) / (1 + c)
    c = ax * tx + az * tz
    kx, ky, kz = ay * tz, az * tx - ax * tz, -ay * tx
    f = (kx * vx + ky * vy + kz * vz) / (1.0 + c)
    qx = c * vx + (ky * vz - kz * vy) + kx * f
    qy = c * vy + (kz * vx - kx * vz) + ky * f
    qz = c * vz + (kx * vy - ky * vx) + kz * f
    pitch = np.arctan2(tz, tx)
    # roll from Rx(roll) = Ry(pitch) Q, using the turned y axis (qx, qy, qz)
    roll = np.arctan2(-tz * qx + tx * qz, qy)
    residual = np.arctan2(np.abs(ay), in_plane)
    return OrientationProjection(pitch, roll, azimuth, residual)
