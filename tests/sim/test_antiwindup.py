"""Anti-windup: a move big enough to saturate the motor voltage for a long time.

A 60 degree step of the base asks for 400 V/rad · 1.05 rad = 419 V; the motor gets 12 V for
about a second. A plain integral winds up meanwhile (to its 8 V limit) and pushes the joint past
the target; freezing it while saturated keeps the overshoot near that of the unsaturated loop.
Measured: 0.21 degrees with anti-windup, 0.81 without. Bound: 0.4 degrees with anti-windup, and
without it at least 3 times more (shown, so that the test can fail)."""

import numpy as np

from kinematics import default_robot
from runtime.sim import ArmSimulator, SimOptions

from simtest_support import hold

STEP = np.radians(60.0)


def _overshoot(anti_windup: bool):
    robot = default_robot()
    sim = ArmSimulator(robot, SimOptions(quantize=False, anti_windup=anti_windup))
    home = np.array(robot.home)
    sim.reset(home)
    target = home.copy()
    target[0] += STEP
    q = hold(sim, target, 2.0)[:, 0]
    return q.max() - target[0], q


def test_saturated_move_overshoot_is_bounded_with_anti_windup():
    with_aw, q = _overshoot(True)
    without, _ = _overshoot(False)
    assert np.degrees(with_aw) < 0.4
    assert without > 3 * max(with_aw, np.radians(0.05))
    # it did saturate: 60 degrees take far longer than the unsaturated loop's ~0.1 s rise
    assert np.argmax(q > default_robot().home[0] + 0.9 * STEP) * 0.01 > 0.8
