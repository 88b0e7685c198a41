"""Issue 17's check-speed changes give the same floats as what they replace."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from kinematics import cartesian_path
from runtime.motion.planner import _path_angles

ROTATIONS = st.integers(0, 2**32 - 1).map(lambda seed: Rotation.random(random_state=seed).as_matrix())


def _followed(r0: np.ndarray, r1: np.ndarray) -> SimpleNamespace:
    return SimpleNamespace(path=cartesian_path.line([0.3, 0.0, 0.2], [0.3, 0.1, 0.2], r0, r1))


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(ROTATIONS, ROTATIONS, st.sampled_from(["random", "same", "tiny", "half"])),
                min_size=1, max_size=300))
def test_batched_path_angles_are_each_paths_own_angle(pairs):
    """One numpy step over many paths (both of rotation_angles' layouts: under and over 256
    matrices) gives each path's `angle` bit for bit, and scipy's angle of the turn."""
    paths = []
    for r0, r1, kind in pairs:
        if kind == "same":
            r1 = r0
        elif kind == "tiny":
            r1 = r0 @ Rotation.from_rotvec([1e-9, -2e-9, 3e-10]).as_matrix()
        elif kind == "half":
            r1 = r0 @ Rotation.from_rotvec([0.0, math.pi - 1e-7, 0.0]).as_matrix()
        paths.append(_followed(r0, r1))
    angles = _path_angles(paths)  # type: ignore[arg-type]
    assert angles == [p.path.angle for p in paths]
    for p, angle in zip(paths, angles):
        turn = Rotation.from_matrix(p.path.start_rotation.T @ p.path.end_rotation).magnitude()
        assert abs(angle - turn) < 1e-7


def test_no_paths_no_angles():
    assert _path_angles([]) == []
