"""Forward kinematics (the paper's MCD block), vectorised over N joint vectors.

Closed form for the vertical articulated 5-DOF family; `forward_dh` multiplies the DH matrices
one by one and serves as the independent reference the tests compare against.

Tool frame: x = approach (along the gripper), y = horizontal, perpendicular to the arm plane,
z = x × y (up when the tool is horizontal). With tool pitch P = q2 + q3 + q4 (ACL's pitch, above
the horizontal) the tool rotation is R = Rz(q1) · Ry(-P) · Rx(q5). At q = 0 the arm is stretched
along +x and R is the identity.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .robot import ArmGeometry, RobotModel


@dataclass(frozen=True)
class Poses:
    """Tool poses for N joint vectors: positions (N, 3) in metres, rotations (N, 3, 3)."""

    positions: np.ndarray
    rotations: np.ndarray
    pitch: np.ndarray  # (N,) ACL pitch: elevation of the approach axis, facing the tip
    roll: np.ndarray  # (N,) roll about the approach axis, in the same frame


def _as_joints(q) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.ndim == 1:
        q = q[None, :]
    if q.ndim != 2 or q.shape[1] != 5:
        raise ValueError(f"expected joint vectors of shape (N, 5), got {q.shape}")
    return q


def tip_positions(geometry: ArmGeometry, q) -> np.ndarray:
    """Tool-tip positions (N, 3): the fast position-only path."""
    q = _as_joints(q)
    g = geometry
    q23 = q[:, 1] + q[:, 2]
    pitch = q23 + q[:, 3]
    r = g.a1 + g.a2 * np.cos(q[:, 1]) + g.a3 * np.cos(q23) + g.d5 * np.cos(pitch)
    out = np.empty((q.shape[0], 3))
    out[:, 0] = r * np.cos(q[:, 0])
    out[:, 1] = r * np.sin(q[:, 0])
    out[:, 2] = g.d1 + g.a2 * np.sin(q[:, 1]) + g.a3 * np.sin(q23) + g.d5 * np.sin(pitch)
    return out


def fill_frames(rot: np.ndarray, ca: np.ndarray, sa: np.ndarray, cp: np.ndarray, sp: np.ndarray,
                cc: np.ndarray, sc: np.ndarray) -> None:
    """rot[..] = Rz(a) Ry(-p) Rx(c) from the angles' cosines and sines: the one formula, shared
    by forward kinematics (which has the cosines already) and `orientation.Orientation` (the
    way in for everyone else)."""
    sb = -sp
    rot[..., 0, 0] = ca * cp
    rot[..., 0, 1] = ca * sb * sc - sa * cc
    rot[..., 0, 2] = ca * sb * cc + sa * sc
    rot[..., 1, 0] = sa * cp
    rot[..., 1, 1] = sa * sb * sc + ca * cc
    rot[..., 1, 2] = sa * sb * cc - ca * sc
    rot[..., 2, 0] = -sb
    rot[..., 2, 1] = cp * sc
    rot[..., 2, 2] = cp * cc


def forward(geometry: ArmGeometry, q) -> Poses:
    """Full tool poses for joint vectors q (N, 5) or (5,).

    Pitch and roll are given in the vertical plane through the base axis and the tip, facing the
    tip: the values the inverse kinematics takes. When the arm reaches back over its base (tip
    behind the base axis) they differ from the joint sums: pitch = pi - (q2 + q3 + q4), roll = q5 + pi.
    """
    q = _as_joints(q)
    n = q.shape[0]
    positions, rotations = np.empty((n, 3)), np.empty((n, 3, 3))
    pitch, roll = np.empty(n), np.empty(n)
    g = geometry
    for lo in range(0, n, _CHUNK):  # blocks that stay in cache
        b = q[lo:lo + _CHUNK]
        q23 = b[:, 1] + b[:, 2]
        arm_pitch = q23 + b[:, 3]
        c1, s1 = np.cos(b[:, 0]), np.sin(b[:, 0])
        cp, sp = np.cos(arm_pitch), np.sin(arm_pitch)
        r = g.a1 + g.a2 * np.cos(b[:, 1]) + g.a3 * np.cos(q23) + g.d5 * cp
        positions[lo:lo + _CHUNK, 0] = r * c1
        positions[lo:lo + _CHUNK, 1] = r * s1
        positions[lo:lo + _CHUNK, 2] = g.d1 + g.a2 * np.sin(b[:, 1]) + g.a3 * np.sin(q23) + g.d5 * sp
        fill_frames(rotations[lo:lo + _CHUNK], c1, s1, cp, sp, np.cos(b[:, 4]), np.sin(b[:, 4]))
        facing_away = r < 0
        canonical = np.where(facing_away, np.pi - arm_pitch, arm_pitch)
        pitch[lo:lo + _CHUNK] = canonical - _TWO_PI * np.rint(canonical * (1.0 / _TWO_PI))
        roll[lo:lo + _CHUNK] = np.where(facing_away, b[:, 4] + np.pi, b[:, 4])
    return Poses(positions=positions, rotations=rotations, pitch=pitch, roll=roll)


_CHUNK = 32768
_TWO_PI = 2.0 * np.pi


#: Maps the last DH frame onto the tool frame above (x along the approach axis z5).
DH_TO_TOOL = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])


def forward_dh(model: RobotModel, q) -> np.ndarray:
    """Homogeneous tool transforms (N, 4, 4) by multiplying the robot file's DH matrices.

    Slow and general: the reference that checks the closed form and the file's structure.
    """
    q = _as_joints(q)
    n = q.shape[0]
    total = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
    for i, joint in enumerate(model.joints):
        theta = q[:, i] + joint.dh.theta_offset
        ct, st = np.cos(theta), np.sin(theta)
        ca, sa = np.cos(joint.dh.alpha), np.sin(joint.dh.alpha)
        a = np.zeros((n, 4, 4))
        a[:, 0, 0], a[:, 0, 1], a[:, 0, 2], a[:, 0, 3] = ct, -st * ca, st * sa, joint.dh.a * ct
        a[:, 1, 0], a[:, 1, 1], a[:, 1, 2], a[:, 1, 3] = st, ct * ca, -ct * sa, joint.dh.a * st
        a[:, 2, 1], a[:, 2, 2], a[:, 2, 3] = sa, ca, joint.dh.d
        a[:, 3, 3] = 1.0
        total = total @ a
    total[:, :3, :3] = total[:, :3, :3] @ DH_TO_TOOL
    return total
