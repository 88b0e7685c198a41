"""Setpoints: the plan sampled at the controller period, in blocks that can be streamed.

Sample k is at t = k · period exactly (integer ticks, so time strictly increases at the period
and never drifts). Sample 0 is the start (home, at rest); each segment contributes its ticks
1..n, the last of which is its end state exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Iterator

import numpy as np

from .motions import at_ticks

if TYPE_CHECKING:
    from .planner import Plan

BLOCK_TICKS = 20_000  # samples per block: bounds memory for long segments


@dataclass(frozen=True, eq=False)
class SetpointBlock:
    tick: np.ndarray  # (n,) int64
    time: np.ndarray  # (n,) s
    q: np.ndarray  # (n, dof) rad
    qd: np.ndarray  # (n, dof) rad/s
    qdd: np.ndarray  # (n, dof) rad/s²
    gripper: np.ndarray  # (n,) opening, m
    instruction: np.ndarray  # (n,) int: index into the program's instructions

    def __len__(self) -> int:
        return int(self.tick.size)


def sample_count(plan: Plan) -> int:
    return plan.ticks + 1


def _start_block(plan: Plan) -> SetpointBlock:
    q = np.array(plan.robot.home, dtype=float)[None, :]
    zero = np.zeros_like(q)
    first = plan.segments[0].index if plan.segments else -1
    return SetpointBlock(np.zeros(1, dtype=np.int64), np.zeros(1), q, zero, zero.copy(),
                         np.array([plan.robot.gripper.max_opening]), np.array([first]))


def iter_blocks(plan: Plan, block_ticks: int = BLOCK_TICKS) -> Iterator[SetpointBlock]:
    """The setpoints in time order, a block at a time."""
    yield _start_block(plan)
    period = plan.period
    for segment in plan.segments:
        if segment.ticks == 0 or segment.motion is None:
            continue
        for first in range(1, segment.ticks + 1, block_ticks):
            local = np.arange(first, min(first + block_ticks, segment.ticks + 1), dtype=np.int64)
            q, qd, qdd = at_ticks(segment.motion, local, period)
            fraction = local / segment.ticks
            gripper = segment.gripper_start + (segment.gripper_end - segment.gripper_start) * fraction
            tick = segment.start_tick + local
            yield SetpointBlock(tick, tick * period, q, qd, qdd, gripper,
                                np.full(local.size, segment.index))


def collect(plan: Plan) -> SetpointBlock:
    """Every setpoint in one block, allocated once (no second copy of the whole run)."""
    n, dof = sample_count(plan), plan.robot.dof
    out = SetpointBlock(np.empty(n, dtype=np.int64), np.empty(n), np.empty((n, dof)), np.empty((n, dof)),
                        np.empty((n, dof)), np.empty(n), np.empty(n, dtype=np.int64))
    for block in iter_blocks(plan):
        rows = block.tick
        for name in ("tick", "time", "q", "qd", "qdd", "gripper", "instruction"):
            getattr(out, name)[rows] = getattr(block, name)
    return out
