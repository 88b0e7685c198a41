"""A controlled stop's sampled setpoints stay inside the acceleration limits wherever the stop
falls: the runner's ticks driven directly (no wall clock), a stop at many points of a long
program. Before: up to 19 % over, from three causes in the ramp: ṙ = 0 while slowing jumped the
rate to 0 in one tick (scaling.advance); the bound held for each tick's ṙ, but the sampled
second difference sees the mean of two ticks' ṙ; and q'' was taken where the step began, not
where it goes (across a piece boundary, the wrong piece's)."""

from __future__ import annotations

import numpy as np
import pytest

from runtime.controller.arm import IdealArm
from runtime.controller.checker import check
from runtime.controller.runner import Command, Runner

from ctl_helpers import ROOT


class _Log:
    def record(self, *args) -> None:
        pass

    def update_run(self, *args, **kwargs) -> None:
        pass


class _Stream:
    def __init__(self) -> None:
        self.samples: list[dict] = []
        self.next_seq = 0

    def telemetry(self, run_id, fields) -> int:
        if run_id is not None:
            self.samples.append(fields)
        self.next_seq += 1
        return self.next_seq - 1

    def event(self, *args, **kwargs) -> int:
        self.next_seq += 1
        return self.next_seq - 1


@pytest.fixture(scope="module")
def pallet(robot):
    import os

    source = open(os.path.join(ROOT, "examples", "palletize.robot")).read()
    return check(source, "palletize.robot", robot).trajectory


@pytest.mark.parametrize("stop_tick", range(150, 3000, 97))
def test_a_stop_anywhere_keeps_sampled_accelerations_inside_the_limits(robot, pallet, stop_tick):
    stream = _Stream()
    runner = Runner(IdealArm(robot), robot, stream, _Log(), policy="stop", arm_kind="ideal")
    runner._cmd_start(Command("start", 1, {"trajectory": pallet, "run_id": 1, "kind": "program"}))
    for _ in range(stop_tick):
        runner._tick()
    runner._ramp_down(runner.active, "stop", "test")
    for _ in range(1000):
        if runner.active is None:
            break
        runner._tick()
    assert runner.active is None
    q = np.array([s["q_ref"] for s in stream.samples])
    accel = np.abs(np.diff(q, n=2, axis=0)) / robot.controller_period ** 2
    limit = np.array(robot.max_accels) * 1.02 + 1e-6  # 6-decimal rounding of q_ref on the wire
    assert np.all(accel <= limit), (np.max(accel / limit), int(np.argmax(np.max(accel / limit, 1))))
