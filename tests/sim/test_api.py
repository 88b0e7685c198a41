"""The simulator's API and its edge cases, by name."""

import dataclasses
import math

import numpy as np
import pytest

from kinematics import default_robot
from runtime.motion.check import check_source
from runtime.run_result import RunResult
from runtime.sim import ArmSimulator, ArmState, SimOptions, simulate

from simtest_support import hold, robot_without_dynamics

PROGRAM = "HOME\nMOVEJ JOINTS(10, 100, -80, -80, 20)\nCLOSE\nMOVEJ JOINTS(0, 110, -90, -90, 0)\n"


def _plan(robot):
    checked = check_source(PROGRAM, "prog.robot", robot)
    assert checked.plan is not None, checked.diagnostics
    return checked.plan


def test_robot_without_dynamics_gives_a_clear_error():
    robot = robot_without_dynamics()
    assert robot.missing_dynamics()[:3] == ("joints[0].dynamics", "joints[0].motor", "joints[0].pid")
    with pytest.raises(ValueError) as info:
        ArmSimulator(robot)
    message = str(info.value)
    assert "arm-without-dynamics.toml" in message and "[joints[4].pid]" in message
    assert "no simulation data" in message
    # it still checks and plans: only the simulation needs the tables
    plan = _plan(robot)
    with pytest.raises(ValueError, match="no simulation data"):
        simulate(plan, robot)


def test_nan_reference_raises():
    robot = default_robot()
    sim = ArmSimulator(robot)
    sim.reset(robot.home)
    bad = list(robot.home)
    bad[2] = math.nan
    zero = [0.0] * 5
    with pytest.raises(ValueError, match=r"q_ref\[2\] is nan"):
        sim.step(bad, zero, zero, 0.075)
    with pytest.raises(ValueError, match="qdd_ref"):
        sim.step(robot.home, zero, [0.0, math.inf, 0, 0, 0], 0.075)
    with pytest.raises(ValueError, match="gripper_ref"):
        sim.step(robot.home, zero, zero, math.nan)
    with pytest.raises(ValueError, match="expected 5 values"):
        sim.step(robot.home[:4], zero, zero, 0.075)
    with pytest.raises(ValueError, match="q0"):
        sim.reset([math.nan] * 5)


def test_quantization_switch_gives_multiples_of_one_count():
    robot = default_robot()
    counts = np.array([j.motor.encoder_counts_per_rad for j in robot.joints])
    target = np.array(robot.home) + np.radians([3.0, -2.0, 1.5, 4.0, 7.0])
    runs = {}
    for quantize in (True, False):
        sim = ArmSimulator(robot, SimOptions(quantize=quantize))
        sim.reset(robot.home)
        runs[quantize] = hold(sim, target, 0.3)
    in_counts = runs[True] * counts
    assert np.abs(in_counts - np.round(in_counts)).max() < 1e-6
    raw = runs[False] * counts
    assert np.abs(raw - np.round(raw)).max() > 0.1
    # one count is 1/141.89 deg on the base; the two runs differ by about that, not more
    assert np.abs(runs[True] - runs[False]).max() < 20 / counts.min()


def test_step_returns_state_at_the_end_of_the_period():
    robot = default_robot()
    sim = ArmSimulator(robot)
    assert sim.period == pytest.approx(0.01)
    state = sim.reset(robot.home)
    assert isinstance(state, ArmState) and state.time == 0.0 and state.gripper == pytest.approx(0.075)
    zero = (0.0,) * 5
    for _ in range(3):
        state = sim.step(robot.home, zero, zero, 0.0)
    assert state.time == pytest.approx(0.03)
    assert len(state.q) == len(state.qd) == len(state.torque) == 5
    assert 0.0 < state.gripper < 0.075  # closing, rate-limited by the 1 s close time
    assert state.gripper >= 0.075 - 3 * 0.01 * 0.075 / robot.gripper.close_time - 1e-12


def test_physics_dt_must_divide_the_period():
    with pytest.raises(ValueError, match="whole number"):
        ArmSimulator(default_robot(), SimOptions(physics_dt=0.003))
    with pytest.raises(ValueError, match="positive"):
        ArmSimulator(default_robot(), SimOptions(physics_dt=0.0))
    ArmSimulator(default_robot(), SimOptions(physics_dt=0.002))


def test_simulate_returns_arrays_over_every_setpoint_and_reports_progress():
    robot = default_robot()
    plan = _plan(robot)
    calls = []
    run = simulate(plan, robot, SimOptions(), progress=lambda done, total: calls.append((done, total)))
    assert isinstance(run, RunResult)
    n = plan.ticks + 1
    for name in ("time", "gripper_ref", "gripper", "instruction"):
        assert getattr(run, name).shape == (n,)
    for name in ("q_ref", "qd_ref", "q", "qd", "torque"):
        assert getattr(run, name).shape == (n, 5)
    assert run.time[1] - run.time[0] == pytest.approx(0.01)
    assert calls and calls[-1] == (n, n)
    assert np.all(np.diff([c[0] for c in calls]) > 0)
    # the arm ends near where the plan ends (plain PID lags a few tenths of a degree at the stop)
    assert np.abs(run.q[-1] - run.q_ref[-1]).max() < np.radians(0.5)
    assert np.abs(run.torque).max() > 1.0  # the shoulder carries the arm


def test_simulate_matches_stepping_by_hand():
    from runtime.motion.setpoints import collect

    robot = default_robot()
    plan = _plan(robot)
    run = simulate(plan, robot, SimOptions(feedforward=True))
    sp = collect(plan)
    sim = ArmSimulator(robot, SimOptions(feedforward=True))
    sim.reset(sp.q[0], sp.gripper[0])
    for k in range(1, 60):
        state = sim.step(sp.q[k - 1], sp.qd[k - 1], sp.qdd[k - 1], sp.gripper[k - 1])
        assert np.array_equal(state.q, run.q[k]) and state.gripper == run.gripper[k]


@pytest.mark.parametrize("options", [SimOptions(), SimOptions(feedforward=True, quantize=False)])
def test_simulate_block_loop_equals_step_bit_for_bit(options):
    """`simulate` runs whole blocks (feedforward in numpy, torques and gripper after the loop);
    `step` one period at a time: every recorded value must be the same float."""
    from runtime.motion.setpoints import collect

    robot = default_robot()
    plan = _plan(robot)
    run = simulate(plan, robot, options)
    sp = collect(plan)
    sim = ArmSimulator(robot, options)
    sim.reset(sp.q[0], sp.gripper[0])
    for k in range(1, len(run)):
        state = sim.step(sp.q[k - 1], sp.qd[k - 1], sp.qdd[k - 1], sp.gripper[k - 1])
        assert np.array_equal(state.q, run.q[k]) and np.array_equal(state.qd, run.qd[k])
        assert np.array_equal(state.torque, run.torque[k]) and state.gripper == run.gripper[k]


def test_gripper_opening_time_zero_is_instant():
    robot = default_robot()
    fast = dataclasses.replace(robot, gripper=dataclasses.replace(robot.gripper, close_time=0.0))
    sim = ArmSimulator(fast)
    sim.reset(fast.home)
    zero = (0.0,) * 5
    for _ in range(20):
        state = sim.step(fast.home, zero, zero, 0.0)
    assert state.gripper < 1e-3  # the 20 ms finger lag only
