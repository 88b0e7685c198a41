"""What the page draws of the arm: the joint frames' origins, the tool pose, the fingers.

Computed here from the kinematics (the same closed form as `kinematics.forward`), so the page
only draws points and never needs to know the arm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kinematics import forward, tip_positions
from kinematics.robot import RobotModel


@dataclass(frozen=True)
class ArmPicture:
    frames_mm: tuple[tuple[float, float, float], ...]  # base, shoulder height, shoulder, elbow, wrist, tip
    fingers_mm: tuple[tuple[float, float, float], ...]  # left finger tip, left root, right root, right tip
    tip_mm: tuple[float, float, float]
    pitch_deg: float
    roll_deg: float


def joint_frames(model: RobotModel, q) -> np.ndarray:
    """Origins (6, 3) in metres of the frames the links join: base, top of the base column,
    shoulder, elbow, wrist, tool tip (the last equals `tip_positions`)."""
    g = model.geometry
    q = np.asarray(q, dtype=float)
    c1, s1 = math.cos(q[0]), math.sin(q[0])
    q23 = q[1] + q[2]
    reach = [0.0, 0.0, g.a1]
    height = [0.0, g.d1, g.d1]
    for length, angle in ((g.a2, q[1]), (g.a3, q23), (g.d5, q23 + q[3])):
        reach.append(reach[-1] + length * math.cos(angle))
        height.append(height[-1] + length * math.sin(angle))
    out = np.array([[r * c1, r * s1, z] for r, z in zip(reach, height)])
    out[-1] = tip_positions(g, q)[0]  # the kinematics' own tip, to the last digit
    return out


def _mm(point: np.ndarray) -> tuple[float, float, float]:
    """A point in m as mm rounded to the micrometre."""
    x, y, z = (round(float(v) * 1000.0, 3) for v in point)
    return x, y, z


def picture(model: RobotModel, q, gripper_mm: float) -> ArmPicture:
    """The arm at joints q (rad) with the gripper open gripper_mm."""
    frames = joint_frames(model, q)
    pose = forward(model.geometry, q)
    tip, rotation = frames[-1], pose.rotations[0]
    approach, side = rotation[:, 0], rotation[:, 1]
    half = max(float(gripper_mm), 0.0) / 2000.0
    finger = 0.03 * approach  # drawn finger length, m
    root = tip - finger
    fingers = (root + half * side + finger, root + half * side,
               root - half * side, root - half * side + finger)
    return ArmPicture(tuple(_mm(p) for p in frames), tuple(_mm(p) for p in fingers), _mm(tip),
                      round(math.degrees(float(pose.pitch[0])), 3),
                      round(math.degrees(float(pose.roll[0])), 3))


def tips_mm(model: RobotModel, q) -> list[list[float]]:
    """Tool tips (mm) for joint vectors q (N, 5)."""
    return np.round(tip_positions(model.geometry, q) * 1000.0, 3).tolist()
