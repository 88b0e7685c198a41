"""MOVES/MOVEC motions sampled together (`path_batch`) give bit for bit what each gives alone,
and the setpoint stream that uses it is unchanged."""

from __future__ import annotations

import numpy as np
import pytest

from kinematics import default_robot
from runtime.motion.check import check_source
from runtime.motion.motions import at_ticks
from runtime.motion.path_batch import batchable, sample_paths
from runtime.motion.setpoints import collect, iter_blocks

PROGRAM = """SPEED 40
MOVEJ XYZPR(300, -150, 200, -90, 0)
MOVES XYZPR(330, 150, 250, -90, 30) SPEED 120 mm/s
MOVES XYZPR(330, 150, 250, -60, 30)
MOVEC XYZPR(300, -150, 200, -90, 0) VIA XYZPR(380, 0, 230, -90, 0)
MOVES XYZPR(300, -150, 200, -90, 0)
MOVES XYZPR(400, 0, 120, -90, -45) SPEED 300 mm/s
DELAY 0.1
MOVES XYZPR(250, 0, 350, -70, 0) SPEED 20%
MOVES OFFS(XYZPR(250, 0, 350, -70, 0), 0, 0, 0.0004)
"""


@pytest.fixture(scope="module")
def plan():
    checked = check_source(PROGRAM, "batch.robot", default_robot())
    assert checked.plan is not None, [d.message for d in checked.diagnostics]
    return checked.plan


def test_batched_path_samples_equal_each_motion_alone_bit_for_bit(plan):
    items, alone = [], []
    for segment in plan.segments:
        if segment.motion is None or not segment.ticks:
            continue
        found = batchable(segment.motion)
        if found is None:
            continue
        # the setpoint ticks, plus times before the start, past the end and on grid points
        ticks = np.concatenate(([-3, 0], np.arange(1, segment.ticks + 1), [segment.ticks + 5]))
        items.append((found[0], found[1], ticks * plan.period))
        alone.append(at_ticks(segment.motion, ticks, plan.period))
    assert len(items) >= 6 and any(f is not None for _, f, _ in items)
    for got, want in zip(sample_paths(items), alone):
        for a, b in zip(got, want):
            assert np.array_equal(a, b)


def test_the_stream_is_the_plan_sampled_segment_by_segment(plan):
    data = collect(plan)
    q, qd, qdd = np.empty_like(data.q), np.empty_like(data.qd), np.empty_like(data.qdd)
    q[0], qd[0], qdd[0] = data.q[0], data.qd[0], data.qdd[0]
    for segment in plan.segments:
        if segment.motion is None or not segment.ticks:
            continue
        local = np.arange(1, segment.ticks + 1)
        rows = segment.start_tick + local
        q[rows], qd[rows], qdd[rows] = at_ticks(segment.motion, local, plan.period)
    assert np.array_equal(q, data.q) and np.array_equal(qd, data.qd) and np.array_equal(qdd, data.qdd)
    ticks = np.concatenate([b.tick for b in iter_blocks(plan, block_ticks=7)])
    assert np.array_equal(ticks, np.arange(plan.ticks + 1))  # long segments still split in blocks


def test_degenerate_motions_are_left_to_their_own_sampling(plan):
    from runtime.motion.motions import Hold

    assert batchable(Hold(np.zeros(5), 1.0)) is None
    assert sample_paths([]) == []
