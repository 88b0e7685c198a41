"""`simulate` runs the loop once for every stretch of setpoints between two FINE stops (or two
progress marks) of a batch: the way the setpoints are cut into batches and stretches must not
change a bit of the run, its waits or its progress calls."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinematics import default_robot
from kinematics.robot import InPosition
from runtime.motion.check import check_source
from runtime.sim import SimOptions, simulate
from runtime.sim import simulator

# DELAY and gripper moves (runs of equal setpoints), a skipped zero-length move, FINE stops
PROGRAM = """HOME
MOVEJ JOINTS(10, 100, -80, -80, 20)
MOVEJ JOINTS(10, 100, -80, -80, 20)
MOVES XYZPR(330, 60, 180, -90, 10) SPEED 150 mm/s
CLOSE
DELAY 0.3
MOVEC XYZPR(330, -60, 180, -90, 0) VIA XYZPR(380, 0, 180, -90, 0) SPEED 100 mm/s
OPEN
MOVEJ JOINTS(-20, 80, -60, -70, 0) SPEED 100
"""
ARRAYS = ("time", "q_ref", "qd_ref", "q", "qd", "torque", "gripper_ref", "gripper", "instruction")


def _run(plan, robot, options):
    calls: list[tuple[int, int]] = []
    run = simulate(plan, robot, options, progress=lambda done, total: calls.append((done, total)))
    return run, calls


@pytest.mark.parametrize("options", [SimOptions(), SimOptions(feedforward=True, in_position=True),
                                     SimOptions(in_position=True, quantize=False)])
def test_batches_and_stretches_of_any_size_give_the_same_run(monkeypatch, options):
    robot = dataclasses.replace(default_robot(), in_position=InPosition(0.0003, 0.5))
    plan = check_source(PROGRAM, "batches.robot", robot).plan
    assert plan is not None
    want, want_calls = _run(plan, robot, options)
    assert len(want.time) > 500 and (want.waits or not options.in_position)
    for batch, every in ((1, 5000), (7, 5000), (150, 40), (20_000, 1), (20_000, 97)):
        monkeypatch.setattr(simulator, "SETPOINT_BATCH", batch)
        monkeypatch.setattr(simulator, "PROGRESS_EVERY", every)
        got, calls = _run(plan, robot, options)
        for name in ARRAYS:
            a, b = np.ascontiguousarray(getattr(got, name)), np.ascontiguousarray(getattr(want, name))
            assert a.shape == b.shape and a.tobytes() == b.tobytes(), (batch, every, name)
        assert got.waits == want.waits
        n = plan.ticks + 1
        assert calls == [(mark, n) for mark in range(every, n + 1, every)] + [(n, n)], (batch, every)
        assert want_calls == [(n, n)]  # (fewer than 5,000 setpoints: no mark before the end)


def test_a_non_finite_setpoint_is_named_in_any_batch(monkeypatch):
    """The first bad setpoint is the one named, as the stream meets them, whatever the batch."""
    robot = default_robot()
    plan = check_source(PROGRAM, "batches.robot", robot).plan
    from runtime.motion import setpoints

    real = setpoints.iter_blocks

    def spoiled(p):
        blocks = list(real(p))
        for block in blocks:
            if block.tick[0] <= 300 <= block.tick[-1]:
                block.qd[300 - int(block.tick[0]), 2] = np.nan
        blocks[-1].q[-1, 1] = np.inf  # a later block: q is checked first, but in its own block
        yield from blocks

    monkeypatch.setattr(setpoints, "iter_blocks", spoiled)
    for batch in (1, 50, 20_000):
        monkeypatch.setattr(simulator, "SETPOINT_BATCH", batch)
        with pytest.raises(ValueError, match="setpoint 300: qd is not finite"):
            simulate(plan, robot, SimOptions())


@functools.lru_cache(maxsize=1)
def _simulator():
    from runtime.sim import ArmSimulator

    return ArmSimulator(default_robot())


def _plain_follow(sim, refs, g):
    """The follow one period at a time, every step taken (no run of equal setpoints skipped)."""
    step_open, step_close = sim._open_rate * sim._period, sim._close_rate * sim._period
    out = []
    for ref in refs:
        g = g + min(max((ref - g) * sim._grip_alpha, -step_close), step_open)
        out.append(g)
    return out


@given(st.lists(st.tuples(st.sampled_from([0.0, 0.0125, 0.03, 0.07, 0.07 + 1e-17, 0.071]),
                          st.integers(1, 120)), max_size=12),
       st.floats(0.0, 0.075))
@settings(max_examples=150, deadline=None)
def test_fingers_follow_runs_of_equal_setpoints_as_period_by_period(runs, g):
    sim = _simulator()
    refs = [ref for ref, count in runs for _ in range(count)]
    assert sim._gripper_follow(refs, g) == _plain_follow(sim, refs, g)


def test_an_arm_on_the_shared_models_steps_as_one_on_copies():
    """`share_model`: the compiled models themselves, and the feedforward computing in the arm's
    own MjData (its state put back after each call): every step the same floats as an arm on
    copies, with its own feedforward MjData."""
    from runtime.motion.setpoints import collect
    from runtime.sim import ArmSimulator

    robot = default_robot()
    plan = check_source(PROGRAM, "batches.robot", robot).plan
    sp = collect(plan)
    options = SimOptions(feedforward=True)
    arms = [ArmSimulator(robot, options), ArmSimulator(robot, options, share_model=True)]
    states = [[arm.reset(sp.q[0], sp.gripper[0])] for arm in arms]
    for k in range(0, 400):
        for arm, log in zip(arms, states):
            log.append(arm.step(sp.q[k], sp.qd[k], sp.qdd[k], sp.gripper[k]))
    assert states[0] == states[1]
    assert max(abs(v) for state in states[1] for v in state.torque) > 0.5  # the arm moved


def test_shared_models_are_the_ones_compiled_from_the_robots_mjcf():
    """`compiled_model` looks the model up by the robot (by its MJCF text when the robot cannot
    be hashed): an equal robot gets the same model, a changed one its own, and the model is
    the MJCF's (the same arrays as compiling it here)."""
    import mujoco

    from runtime.sim.mjcf import build_mjcf, compiled_model, load_model

    robot = default_robot()
    renamed = dataclasses.replace(robot, name=robot.name + " (copy)")
    model = compiled_model(robot)
    assert compiled_model(dataclasses.replace(robot)) is model
    assert compiled_model(robot, gravity=False) is not model
    off = compiled_model(robot, constraints=False)
    assert off is not model and off.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    assert not model.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    fresh = mujoco.MjModel.from_xml_string(build_mjcf(renamed, gravity=False, physics_dt=0.002))
    shared = compiled_model(renamed, gravity=False, physics_dt=0.002)
    for name in ("body_mass", "body_inertia", "dof_armature", "dof_damping", "actuator_gainprm",
                 "jnt_range", "opt.timestep"):
        owner_a, owner_b = (fresh.opt, shared.opt) if name.startswith("opt.") else (fresh, shared)
        field = name.removeprefix("opt.")
        assert np.array_equal(getattr(owner_a, field), getattr(owner_b, field)), name
    assert load_model(robot) is not model  # load_model: the caller's own copy


@given(st.lists(st.sampled_from([0.0, -0.0, 0.5, 1.0]), min_size=1, max_size=300), st.data())
@settings(max_examples=200, deadline=None)
def test_a_run_ends_where_the_values_first_change(values, data):
    from runtime.sim.simulator import _run_end

    start = data.draw(st.integers(0, len(values) - 1))
    end = start + 1
    while end < len(values) and values[end] == values[start]:
        end += 1
    assert _run_end(values, start, values[start]) == end
