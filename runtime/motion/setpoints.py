"""Setpoints: the plan sampled at the controller period, in blocks that can be streamed.

Sample k is at t = k · period exactly (integer ticks, so time strictly increases at the period
and never drifts). Sample 0 is the start (home, at rest); each segment contributes its ticks
1..n, the last of which is its end state exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Iterator

import numpy as np

from .motions import Motion, PathMotion, Sample, Stretched, at_ticks
from .path_sampling import PathSampler, sample_many

if TYPE_CHECKING:
    from .planner import Plan, Segment

BLOCK_TICKS = 20_000  # samples per block: bounds memory for long segments
BATCH_TICKS = 2_048  # setpoints of short segments sampled together. A window's numpy calls cost
# about 50 us whatever its size, so the larger the fewer; the limit was the allocator: temporaries
# of about 1 kB a setpoint, above twice the largest block glibc had handed back, were given back
# to the system at every stream's end and page-faulted in again (2,048 then took 400 faults a
# pass of 9,703 setpoints and ran slower than 1,024). `sample_many` now keeps its temporaries
# under that bound by construction (see there): 2,048 runs 1.3x the 1,024 rate, 4,096 no faster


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
    """The setpoints in time order, a block at a time (a segment's ticks, or `block_ticks` of a
    longer one). Short segments are taken a window of about `block_ticks` setpoints at a time,
    and the MOVES/MOVEC motions of a window sampled together (`path_sampling.sample_many`: the
    same values, without paying numpy's per-call cost once per short move)."""
    yield _start_block(plan)
    window: list[Segment] = []
    size = 0
    for segment in plan.segments:
        if segment.ticks == 0 or segment.motion is None:
            continue
        if segment.ticks > block_ticks:
            yield from _window(plan, window)
            window, size = [], 0
            yield from _long_segment(plan, segment, block_ticks)
            continue
        if size + segment.ticks > min(block_ticks, BATCH_TICKS):
            yield from _window(plan, window)
            window, size = [], 0
        window.append(segment)
        size += segment.ticks
    yield from _window(plan, window)


def _block(plan: Plan, segment: Segment, local: np.ndarray, sample: Sample,
           tick: np.ndarray | None = None, time: np.ndarray | None = None) -> SetpointBlock:
    """The segment's setpoints at its ticks `local` (1..ticks); `tick` and `time`, when given,
    are start_tick + local and tick * period, already computed for a whole window."""
    q, qd, qdd = sample
    if segment.gripper_end == segment.gripper_start:  # start + 0 * fraction
        gripper = np.empty(local.size)
        gripper.fill(segment.gripper_start + 0.0)
    else:
        fraction = local / segment.ticks
        gripper = segment.gripper_start + (segment.gripper_end - segment.gripper_start) * fraction
    if tick is None or time is None:
        tick = segment.start_tick + local
        time = tick * plan.period
    instruction = np.empty(local.size, dtype=np.int64)  # np.full's values, without its Python layer
    instruction.fill(segment.index)
    return SetpointBlock(tick, time, q, qd, qdd, gripper, instruction)


def _long_segment(plan: Plan, segment: Segment, block_ticks: int) -> Iterator[SetpointBlock]:
    assert segment.motion is not None
    for first in range(1, segment.ticks + 1, block_ticks):
        local = np.arange(first, min(first + block_ticks, segment.ticks + 1), dtype=np.int64)
        yield _block(plan, segment, local, at_ticks(segment.motion, local, plan.period))


def _window(plan: Plan, segments: list[Segment]) -> Iterator[SetpointBlock]:
    """Blocks of short segments, one each; their path motions sampled in batches (one per
    solver and branch). Every segment's local ticks 1..n and their times n * period are the
    first n of one range (at_ticks' values, computed once for the window), and the window's
    ticks, times, gripper openings and instruction indices are made once for all its blocks,
    each block a slice of them (a numpy call costs about a microsecond: per window, not per
    segment)."""
    if not segments:
        return
    counts = [s.ticks for s in segments]
    local = np.arange(1, max(counts) + 1, dtype=np.int64)
    local_time = local * plan.period
    groups: dict[tuple[int, int], list[tuple[int, PathSampler, float | None, float]]] = {}
    for k, segment in enumerate(segments):
        assert segment.motion is not None
        found = _batchable(segment.motion) if segment.ticks <= BATCH_TICKS else None
        if found is not None:  # (a longer one is sampled alone, in chunks)
            groups.setdefault((id(found[0].solver), found[0].branch), []).append((k, *found))
    batched: dict[int, Sample] = {}
    for members in groups.values():
        sampled = sample_many([(sampler, factor, duration, local_time[:counts[k]])
                               for k, sampler, factor, duration in members])
        if sampled is not None:
            batched.update(zip((k for k, _, _, _ in members), sampled))
    # the window's ticks in one range when its segments follow each other (they do: segments
    # without ticks contribute none)
    first = segments[0].start_tick
    contiguous = all(a.start_tick + a.ticks == b.start_tick for a, b in zip(segments, segments[1:]))
    total = sum(counts)
    ticks = np.arange(first + 1, first + 1 + total, dtype=np.int64) if contiguous else None
    times = None if ticks is None else ticks * plan.period
    # start + 0 * fraction where the opening does not change (np.repeat copies the values)
    gripper = np.repeat(np.array([s.gripper_start + 0.0 for s in segments]), counts)
    instruction = np.repeat(np.array([s.index for s in segments], dtype=np.int64), counts)
    offset = 0
    for k, segment in enumerate(segments):
        assert segment.motion is not None
        n = counts[k]
        end = offset + n
        sample = batched[k] if k in batched else segment.motion.at(local_time[:n])
        if segment.gripper_end != segment.gripper_start:
            change = segment.gripper_end - segment.gripper_start
            gripper[offset:end] = segment.gripper_start + change * (local[:n] / n)
        if ticks is None or times is None:
            tick = segment.start_tick + local[:n]
            time = tick * plan.period
        else:
            tick, time = ticks[offset:end], times[offset:end]
        yield SetpointBlock(tick, time, *sample, gripper[offset:end], instruction[offset:end])
        offset = end


def _batchable(motion: Motion) -> tuple[PathSampler, float | None, float] | None:
    """(sampler, stretch factor or None, the path motion's duration) when `sample_many` takes
    this motion; degenerate paths and anything else go through their own `at`."""
    factor = None
    if isinstance(motion, Stretched):
        factor, motion = motion.factor, motion.motion
    if isinstance(motion, PathMotion) and motion.s.size >= 2:
        sampler = motion.sampler
        if sampler.batchable:
            return sampler, factor, motion.duration
    return None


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
