"""`simulate` logs, bit for bit, what the straightforward controller loop gives: a model compiled
from the MJCF here, `PidBank.update` on the encoder readings once a period, the feedforward of
each setpoint in plain floats (`Feedforward.volts`), the voltages copied into `ctrl` and one
`mj_step` per physics step, the gripper followed period by period. Everything the simulator does
to be fast (the compiled model copied, the generated control loop, `mj_step` with nstep, the
feedforward's inverse dynamics done once per run of identical rows, the setpoint stream's
batches, the records kept as bytes) must leave every logged array unchanged."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from kinematics import default_robot
from runtime.motion.check import check_file, check_source
from runtime.motion.setpoints import collect
from runtime.sim import SimOptions, simulate
from runtime.sim.feedforward import Feedforward
from runtime.sim.mjcf import build_mjcf, simulated_joints
from runtime.sim.pid import PidBank
from runtime.sim.simulator import GRIPPER_TIME_CONSTANT

EXAMPLES = Path(__file__).parents[2] / "examples"


def reference_run(plan, robot, options: SimOptions) -> dict[str, np.ndarray]:
    """The run's logged arrays, one period at a time in the plainest form."""
    import mujoco

    xml = build_mjcf(robot, gravity=options.gravity, physics_dt=options.physics_dt)
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    tables = simulated_joints(robot)
    motors = [t.motor for t in tables]
    period = robot.controller_period
    substeps = round(period / options.physics_dt)
    counts = np.array([m.encoder_counts_per_rad for m in motors]) if options.quantize else None
    pid = PidBank([t.pid for t in tables], [m.voltage for m in motors], period,
                  anti_windup=options.anti_windup, encoder_counts=None if counts is None else counts.tolist())
    ff = Feedforward(mujoco.MjModel.from_xml_string(xml), robot, period) if options.feedforward else None
    sp = collect(plan)

    def measure(q):
        return q if counts is None else np.floor(q * counts + 0.5) / counts

    data.qpos[:] = sp.q[0]
    mujoco.mj_forward(model, data)
    pid.reset(measure(data.qpos.copy()).tolist())
    g = min(max(float(sp.gripper[0]), 0.0), robot.gripper.max_opening)
    alpha = 1.0 - math.exp(-period / GRIPPER_TIME_CONSTANT)
    grip = robot.gripper
    step_open = (grip.max_opening / grip.open_time if grip.open_time > 0 else math.inf) * period
    step_close = (grip.max_opening / grip.close_time if grip.close_time > 0 else math.inf) * period
    true_q, qd, volts, gripper = [data.qpos.copy()], [data.qvel.copy()], [np.zeros(robot.dof)], [g]
    for k in range(len(sp.q) - 1):
        feedforward = ff.volts(sp.q[k], sp.qd[k], sp.qdd[k]) if ff is not None else None
        u = pid.update(sp.q[k].tolist(), data.qpos.tolist(), feedforward)  # the PID reads the encoders
        data.ctrl[:] = u
        for _ in range(substeps):
            mujoco.mj_step(model, data)
        true_q.append(data.qpos.copy())
        qd.append(data.qvel.copy())
        volts.append(np.array(u))
        move = min(max((float(sp.gripper[k]) - g) * alpha, -step_close), step_open)
        g = g + move
        gripper.append(g)
    true = np.array(true_q)
    gain = np.array([m.joint_torque_per_volt for m in motors])
    emf = np.array([m.joint_emf_damping for m in motors])
    torque = np.zeros_like(true)
    torque[1:] = gain * np.array(volts)[1:] - emf * (true[1:] - true[:-1]) * (1.0 / period)
    return {"time": sp.time, "q_ref": sp.q, "qd_ref": sp.qd, "gripper_ref": sp.gripper, "instruction": sp.instruction,
            "q": measure(true), "qd": np.array(qd), "torque": torque, "gripper": np.array(gripper)}


def assert_same_bits(got: np.ndarray, want: np.ndarray, name: str) -> None:
    got, want = np.asarray(got), np.asarray(want)
    assert got.shape == want.shape, name
    assert np.ascontiguousarray(got).tobytes() == np.ascontiguousarray(want, dtype=got.dtype).tobytes(), name


MIXED = """HOME
MOVEJ JOINTS(10, 100, -80, -80, 20) SPEED 80
MOVES XYZPR(330, 60, 180, -90, 10) SPEED 150 mm/s
CLOSE
DELAY 0.3
MOVEC XYZPR(330, -60, 180, -90, 0) VIA XYZPR(380, 0, 180, -90, 0) SPEED 100 mm/s
OPEN
"""


@pytest.mark.parametrize("feedforward", [False, True])
@pytest.mark.parametrize("program", ["pick_and_place", "mixed"])
def test_simulate_logs_what_the_plain_loop_gives_bit_for_bit(feedforward, program):
    robot = default_robot()
    if program == "mixed":
        plan = check_source(MIXED, "mixed.robot", robot).plan
    else:
        plan = check_file(str(EXAMPLES / f"{program}.robot"), robot).plan
    assert plan is not None
    options = SimOptions(feedforward=feedforward)
    run = simulate(plan, robot, options)
    want = reference_run(plan, robot, options)
    assert len(run.q) == len(want["q"]) > 300
    for name, values in want.items():
        assert_same_bits(getattr(run, name), values, name)
    assert np.abs(run.torque).max() > 0.1 and np.abs(np.diff(run.gripper)).max() > 0  # the arm and fingers moved


def test_ideal_encoders_and_no_gravity_too():
    robot = default_robot()
    plan = check_source(MIXED, "mixed.robot", robot).plan
    options = SimOptions(quantize=False, gravity=False, feedforward=True)
    run = simulate(plan, robot, options)
    for name, values in reference_run(plan, robot, options).items():
        assert_same_bits(getattr(run, name), values, name)


def test_a_second_run_is_the_first_bit_for_bit():
    """The compiled model is kept and copied: a run does not change the next one's."""
    robot = default_robot()
    plan = check_source(MIXED, "mixed.robot", robot).plan
    first = simulate(plan, robot, SimOptions(feedforward=True))
    simulate(plan, robot, SimOptions(feedforward=False, gravity=False))
    again = simulate(plan, robot, SimOptions(feedforward=True))
    for name in ("q", "qd", "torque", "gripper"):
        assert_same_bits(getattr(again, name), getattr(first, name), name)


def _plain_first_in_band(offsets, band):
    """The loop `_hold` had: each row's length as np.linalg.norm takes it, up to the first in band."""
    errors = []
    for tip in offsets:
        errors.append(math.sqrt(tip.dot(tip)))
        if errors[-1] <= band:
            break
    return len(errors), errors[-1]


@pytest.mark.parametrize("seed", range(4))
def test_first_in_band_is_the_row_by_row_search(seed):
    from runtime.sim.simulator import _first_in_band

    rng = np.random.default_rng(seed)
    band = 5e-4
    offsets = rng.normal(size=(8, 3)) * rng.uniform(1e-4, 2e-3, (8, 1))
    # rows right at the band, an ulp either side of it, and all far out / all in
    on = offsets[3] / np.linalg.norm(offsets[3]) * band
    for rows in (offsets, np.vstack([offsets[:3] * 10, on, offsets[4:]]),
                 np.vstack([offsets[:2] * 10, on * (1 + 2e-16), on * (1 - 2e-16)]),
                 offsets * 100, offsets * 1e-3, np.zeros((1, 3)), np.full((2, 3), 1e-170)):
        assert _first_in_band(rows, band) == _plain_first_in_band(rows, band)


def test_fine_waits_log_the_held_target_and_the_fingers():
    """Every row of a FINE wait holds the move's target at rest, with its instruction, its time
    on the period grid and the fingers following their setpoint (as `step` gives them)."""
    import dataclasses

    from kinematics.robot import InPosition

    robot = dataclasses.replace(default_robot(), in_position=InPosition(0.0002, 1.0))
    plan = check_source(MIXED, "mixed.robot", robot).plan
    options = SimOptions(in_position=True)
    run = simulate(plan, robot, options)
    assert run.waits and sum(w.ticks for w in run.waits) > 20
    for w in run.waits:
        rows = slice(w.row + 1, w.row + 1 + w.ticks)
        assert_same_bits(run.q_ref[rows], np.broadcast_to(run.q_ref[w.row], (w.ticks, robot.dof)), "q_ref")
        assert not run.qd_ref[rows].any()
        assert_same_bits(run.time[rows], np.arange(rows.start, rows.stop) * plan.period, "time")
        assert (run.instruction[rows] == w.instruction).all()
        assert (run.gripper_ref[rows] == run.gripper_ref[w.row]).all()
    # the fingers, row by row, as `ArmSimulator.step` follows them (the waits' rows included)
    from runtime.sim import ArmSimulator

    sim = ArmSimulator(robot, options)
    sim.reset(run.q_ref[0], run.gripper_ref[0])
    fingers = [sim._gripper]
    for k in range(len(run.time) - 1):
        fingers.append(sim._gripper_follow([float(run.gripper_ref[k])], fingers[-1])[0])
    assert_same_bits(run.gripper, np.array(fingers), "gripper")
