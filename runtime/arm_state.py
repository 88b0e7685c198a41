"""What an arm reports after each controller period (the simulator and the ideal arm alike)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ArmState:
    time: float
    q: tuple[float, ...]  # measured joints (after quantization if on), rad
    qd: tuple[float, ...]  # joint speeds from the physics (no tachometer noise), rad/s
    torque: tuple[float, ...]  # motor torque at the joint, mean over the last period, N·m
    gripper: float  # finger opening, m
