"""The jump test skips segments whose joints move less than QUIET_STEP (kinematics.path_ik):
the bounds that make that safe hold, and skipping changes no decision and no reported number."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from kinematics import default_robot
from kinematics.forward import tip_positions
from kinematics.orientation import rotation_angles
from kinematics.path_ik import (JUMP_ANGLE, JUMP_TOLERANCE, QUIET_STEP, SHORT_SEGMENT_BEND, path_jumps,
                                track_frames)

ROBOT = default_robot()
GEOMETRY = ROBOT.geometry
REACH = GEOMETRY.a1 + GEOMETRY.a2 + GEOMETRY.a3 + GEOMETRY.d5

_angle = st.floats(-3.2, 3.2, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(st.lists(_angle, min_size=5, max_size=5), st.lists(st.floats(-1, 1, allow_nan=False), min_size=5, max_size=5),
       st.floats(1e-6, 4 * QUIET_STEP))
def test_a_short_segment_bends_less_than_the_bounds(start, direction, size):
    """Midpoint of the tip within SHORT_SEGMENT_BEND R s² of the chord's, detour of the frame
    within s²/4, for any joints and any direction (s: the joints' summed step)."""
    d = np.array(direction)
    if not np.abs(d).sum() > 1e-9:
        return
    d *= size / np.abs(d).sum()
    a = np.array(start)
    q = np.stack((a, a + 0.5 * d, a + d))
    s = float(np.abs(d).sum())
    tips = tip_positions(GEOMETRY, q)
    assert np.linalg.norm(tips[1] - 0.5 * (tips[0] + tips[2])) <= SHORT_SEGMENT_BEND * REACH * s * s + 1e-15
    frames = track_frames(q.T)
    detour = (rotation_angles(frames[0:1], frames[1:2]) + rotation_angles(frames[1:2], frames[2:3])
              - rotation_angles(frames[0:1], frames[2:3]))[0]
    assert detour <= 0.25 * s * s + 1e-9
    if s <= QUIET_STEP:  # the bounds at the largest skipped step, against the tolerances
        assert SHORT_SEGMENT_BEND * REACH * s * s <= 0.5 * JUMP_TOLERANCE and 0.25 * s * s < JUMP_ANGLE


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.integers(2, 30), st.floats(0.0005, 0.05), st.integers(0, 40)), min_size=1, max_size=6),
       st.integers(0, 2 ** 32 - 1))
def test_skipping_quiet_segments_changes_nothing(paths, seed):
    """Paths of smooth joint tracks with a jump here and there (a sudden step, a base flip):
    path_jumps with the positions (skipping quiet segments) equals measuring every segment."""
    rng = np.random.default_rng(seed)
    tracks, mids, axis = [], [], []
    for count, step, jump_at in paths:
        q = np.cumsum(rng.normal(0, step, (count, 5)), axis=0) + rng.uniform(-1, 1, 5)
        if jump_at < count - 1:
            q[jump_at + 1:] += rng.choice([0.05, 0.5, np.pi])  # a jump of the joints
        tips = tip_positions(GEOMETRY, q)
        tracks.append(q.T)
        mids.append(0.5 * (tips[:-1] + tips[1:]) + rng.normal(0, 1e-4, (count - 1, 3)))
        axis.append(rng.random(count) < 0.05)
    offsets = np.concatenate(([0], np.cumsum([t.shape[1] for t in tracks])))
    track, midpoints, on_axis = np.concatenate(tracks, axis=1), np.concatenate(mids), np.concatenate(axis)
    positions = tip_positions(GEOMETRY, track.T)
    assert path_jumps(GEOMETRY, track, offsets, midpoints, on_axis, positions=positions) == \
        path_jumps(GEOMETRY, track, offsets, midpoints, on_axis)
