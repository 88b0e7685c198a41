"""The generated control loop (runtime.sim.control_loop) is the PID of `PidBank.update`, float
for float: against the plain per-period implementation on a made-up plant with saturation,
anti-windup on and off, encoders on some joints, feedforward; and the whole `simulate`, FINE
waits included, against a run of `ArmSimulator.step` one period at a time."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from kinematics import default_robot, tip_positions
from kinematics.robot import InPosition
from runtime.motion.check import check_source
from runtime.motion.setpoints import collect
from runtime.sim import ArmSimulator, SimOptions, simulate
from runtime.sim.control_loop import compile_loop, gains_row, source
from runtime.sim.pid import PidBank

from simtest_support import with_joints


class _Gains:
    def __init__(self, kp, ki, kd, tf, ilim):
        self.kp, self.ki, self.kd, self.derivative_filter, self.integral_limit = kp, ki, kd, tf, ilim


class _Plant:
    """A toy arm for the loop: each step moves the joints by the held voltage (with a
    joint-dependent gain and a little cross-talk), so the PID has something to chase."""

    def __init__(self, n: int):
        self.qpos = np.zeros(n)
        self.qvel_array = np.zeros(n)
        self.ctrl_array = np.zeros(n)
        self.ctrl = memoryview(self.ctrl_array)
        self.qvel = memoryview(self.qvel_array)
        self.qpos_bytes = memoryview(self.qpos)
        self.gain = np.linspace(0.002, 0.004, n)

    def step(self, model, data, nstep):
        u = self.ctrl_array
        for _ in range(nstep):
            self.qvel_array[:] = self.gain * u + 0.1 * np.roll(self.qvel_array, 1) * 0.5
            self.qpos += self.qvel_array * 0.001


def _bank(n, rng, anti_windup, counts):
    gains = [_Gains(rng.uniform(20, 200), rng.uniform(0, 400), rng.uniform(0, 3), rng.uniform(0.001, 0.02),
                    rng.uniform(1, 6)) for _ in range(n)]
    return PidBank(gains, [12.0] * n, 0.01, anti_windup=anti_windup, encoder_counts=counts)


def _reference(bank, plant, refs, ffs):
    """The plain loop: PidBank.update per period, voltages copied into ctrl, step."""
    out_q, out_qd, out_u = [], [], []
    q = plant.qpos.tolist()
    for k, r in enumerate(refs):
        u = bank.update(r, q, None if ffs is None else ffs[k])
        plant.ctrl_array[:] = u
        plant.step(None, None, 10)
        q = plant.qpos.tolist()
        out_q += q
        out_qd += plant.qvel_array.tolist()
        out_u += u
    return out_q, out_qd, out_u


@pytest.mark.parametrize("n", [1, 5])
@pytest.mark.parametrize("anti_windup", [True, False])
@pytest.mark.parametrize("feedforward", [False, True])
@pytest.mark.parametrize("seed", [0, 1])
def test_generated_loop_is_pidbank_float_for_float(n, anti_windup, feedforward, seed):
    rng = np.random.default_rng(seed)
    counts = [0.0 if k % 2 else rng.uniform(500, 5000) for k in range(n)]  # some joints ideal
    periods = 300
    # steps large enough to saturate the 12 V output and hit the integral limit
    refs = np.repeat(rng.uniform(-1.5, 1.5, (6, n)), periods // 6, axis=0).tolist()
    ffs = rng.uniform(-8, 8, (periods, n)).tolist() if feedforward else None
    bank_a, bank_b = _bank(n, np.random.default_rng(seed + 10), anti_windup, counts), \
        _bank(n, np.random.default_rng(seed + 10), anti_windup, counts)
    bank_a.reset([0.0] * n)
    bank_b.reset([0.0] * n)
    plant_a, plant_b = _Plant(n), _Plant(n)
    expected = _reference(bank_a, plant_a, refs, ffs)
    assert any(bank_a.saturated) or max(abs(u) for u in expected[2]) == 12.0  # it did saturate

    run = compile_loop(bank_b.joint_gains(), anti_windup, feedforward)
    got_q, got_qd, got_u, last = bytearray(), bytearray(), bytearray(), plant_b.qpos.tolist()
    for start in range(0, periods, 70):  # in blocks: the state carries over between calls
        block = refs[start:start + 70]
        q, qd, u, last = run(gains_row(bank_b.joint_gains()), bank_b.inv_period, block,
                             None if ffs is None else ffs[start:start + 70], last,
                             *bank_b.state_lists(), plant_b.ctrl, plant_b.step, None, None, 10,
                             plant_b.qpos, plant_b.qpos_bytes, plant_b.qvel)
        got_q += q
        got_qd += qd
        got_u += u
    for got, want in zip((got_q, got_qd, got_u), expected):
        assert np.frombuffer(bytes(got), dtype=np.float64).tolist() == want
    assert [list(x) for x in bank_b.state_lists()] == [list(x) for x in bank_a.state_lists()]


def test_the_loop_text_depends_on_the_shape_only():
    text = source([True, False], anti_windup=True, feedforward=True)
    assert "floor(y0" in text and "floor(y1" not in text and "base += f1" in text
    assert "e != 0" in text and "e != 0" not in source([True], anti_windup=False, feedforward=False)
    strong = with_joints(kp=500.0)
    one = ArmSimulator(default_robot())._loop
    assert ArmSimulator(strong)._loop is one  # other gains: the same compiled function
    with pytest.raises(ValueError, match="at least one joint"):
        source([], anti_windup=True, feedforward=False)


def test_save_and_restore_replay_the_same_floats():
    robot = default_robot()
    sim = ArmSimulator(robot)
    sim.reset(robot.home)
    target = [robot.home[0] + 0.3] + list(robot.home[1:])
    sim._run([target] * 7, None)
    saved = sim._save()
    first = sim._run([target] * 9, None)
    sim._restore(saved)
    again = sim._run([target] * 9, None)
    for a, b in zip((first.q, first.qd, first.volts), (again.q, again.qd, again.volts)):
        assert np.array_equal(a, b)


PROGRAM = """HOME
MOVEJ JOINTS(10, 100, -80, -80, 20)
MOVEJ JOINTS(-20, 80, -60, -70, 0) SPEED 100
CLOSE
MOVEJ JOINTS(0, 110, -90, -90, 0) SPEED 100
DELAY 0.2
"""


def _stepped(plan, robot, options):
    """`simulate` written the plain way: `step` once a period and, at a FINE stop, once a period
    more until the tip is in the band (the check before every period, as the manual says)."""
    sim = ArmSimulator(robot, options)
    sp = collect(plan)
    fine = {seg.end_tick for seg in plan.segments if seg.fine}
    band = robot.in_position.band
    most = max(1, math.ceil(robot.in_position.timeout / plan.period - 1e-9))
    first = sim.reset(sp.q[0], sp.gripper[0])
    q, qd, torque, waits = [first.q], [first.qd], [first.torque], []
    for k in range(len(sp.q) - 1):
        state = sim.step(sp.q[k], sp.qd[k], sp.qdd[k], sp.gripper[k])
        q.append(state.q)
        qd.append(state.qd)
        torque.append(state.torque)
        if k + 1 in fine and options.in_position:
            goal = tip_positions(robot.geometry, sp.q[k + 1][None, :])[0]
            held = 0
            while np.linalg.norm(tip_positions(robot.geometry, np.array([q[-1]]))[0] - goal) > band \
                    and held < most:
                state = sim.step(sp.q[k + 1], np.zeros(5), np.zeros(5), sp.gripper[k + 1])
                q.append(state.q)
                qd.append(state.qd)
                torque.append(state.torque)
                held += 1
            waits.append(held)
    return np.array(q), np.array(qd), np.array(torque), waits


@pytest.mark.parametrize("feedforward, band, timeout", [(False, 0.0005, 2.0), (True, 0.00002, 2.0),
                                                      (False, 0.00001, 0.25)])
def test_simulate_equals_stepping_one_period_at_a_time(feedforward, band, timeout):
    robot = dataclasses.replace(default_robot(), in_position=InPosition(band, timeout))
    plan = check_source(PROGRAM, "t.robot", robot).plan
    options = SimOptions(feedforward=feedforward, in_position=True)
    run = simulate(plan, robot, options)
    q, qd, torque, waits = _stepped(plan, robot, options)
    assert [w.ticks for w in run.waits] == waits and sum(waits) > 8  # waits longer than a chunk
    assert any(w.in_position for w in run.waits) == (timeout > 1)  # the short timeout ends them
    assert np.array_equal(run.q, q)
    assert np.array_equal(run.qd, qd)
    assert np.array_equal(run.torque, torque)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_one_rows_feedforward_in_floats_is_the_blocks(seed):
    """`Feedforward.volts` (plain floats, for `step`) gives `volts_block`'s volts exactly, at
    rest, slow (inside the friction fade) and fast."""
    robot = default_robot()
    sim = ArmSimulator(robot, SimOptions(feedforward=True))
    rng = np.random.default_rng(seed)
    q = np.array(robot.home) + rng.uniform(-0.5, 0.5, (40, 5))
    qd = rng.uniform(-1.0, 1.0, (40, 5)) * rng.choice([0.0, 1e-4, 1.0], (40, 1))
    qdd = rng.uniform(-3.0, 3.0, (40, 5))
    block = sim._ff.volts_block(q, qd, qdd)
    assert [sim._ff.volts(q[k], qd[k], qdd[k]) for k in range(40)] == block
