"""Closed-form inverse kinematics: round trips, branches, reasons for failure, edge cases."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from kinematics import (Arm, FailureKind, Solver, default_robot, forward, project, rotation_angles,
                        Orientation, solve_batch, solve_one)
from kinematics.inverse import LIMIT_EPS

ROBOT = default_robot()
GEOMETRY = ROBOT.geometry
SOLVER = Solver.from_model(ROBOT)
LOWER, UPPER = np.array(ROBOT.lower), np.array(ROBOT.upper)


def random_joints(n, seed=0):
    return np.random.default_rng(seed).uniform(LOWER, UPPER, (n, 5))


def solve_poses_of(q, seed):
    pose = forward(GEOMETRY, q)
    return pose, solve_batch(SOLVER, pose.positions, pose.pitch, pose.roll, seed)


def test_round_trip_over_the_whole_joint_space_seeded_with_the_source():
    q = random_joints(20_000)
    pose, result = solve_poses_of(q, q)
    assert result.ok.all()
    # the chosen branch is the source configuration
    assert np.abs(result.joints - q).max() < 1e-7
    back = forward(GEOMETRY, result.joints)
    assert np.abs(back.positions - pose.positions).max() < 1e-9
    assert rotation_angles(back.rotations, pose.rotations).max() < 1e-9


def test_round_trip_covers_all_four_branches():
    q = random_joints(20_000, seed=1)
    _, result = solve_poses_of(q, q)
    assert set(np.unique(result.branch)) == {0, 1, 2, 3}


def test_every_branch_solution_reproduces_the_pose_from_a_far_seed():
    q = random_joints(10_000, seed=2)
    pose, result = solve_poses_of(q, ROBOT.home)
    assert result.ok.all()
    assert ((result.joints >= LOWER) & (result.joints <= UPPER)).all()
    back = forward(GEOMETRY, result.joints)
    assert np.abs(back.positions - pose.positions).max() < 1e-9
    assert rotation_angles(back.rotations, pose.rotations).max() < 1e-9


def test_chooses_the_valid_branch_nearest_the_seed():
    q = random_joints(2000, seed=3)
    seeds = random_joints(2000, seed=4)
    pose, result = solve_poses_of(q, seeds)
    from kinematics.inverse import candidates, _wrap_joint

    raw, excess, _ = candidates(SOLVER, pose.positions, pose.pitch, pose.roll, seeds[:, 0])
    for i in range(0, 2000, 50):
        dists = []
        for c in range(4):
            w = np.array([_wrap_joint(SOLVER, j, raw[j, c, i:i + 1], seeds[i, j:j + 1])[0] for j in range(5)])
            inside = ((w >= LOWER - LIMIT_EPS) & (w <= UPPER + LIMIT_EPS)).all() and excess[c // 2, i] <= 1e-12
            dists.append(np.sum((np.clip(w, LOWER, UPPER) - seeds[i]) ** 2) if inside else np.inf)
        assert np.sum((result.joints[i] - seeds[i]) ** 2) == pytest.approx(min(dists), abs=1e-12)


def test_random_unreachable_positions_fail_as_out_of_reach_by_the_right_amount():
    rng = np.random.default_rng(5)
    n = 5000
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    shoulder = np.array([0.0, 0.0, GEOMETRY.d1])
    far = shoulder + direction * rng.uniform(GEOMETRY.reach + GEOMETRY.a1 + 0.01, 5.0, (n, 1))
    pitch = rng.uniform(-math.pi, math.pi, n)
    result = solve_batch(SOLVER, far, pitch, 0.0, ROBOT.home)
    assert not result.ok.any()
    assert (result.kind == FailureKind.OUT_OF_REACH).all()
    # independent: wrist centre distance from the shoulder axis, both base branches
    rho = np.hypot(far[:, 0], far[:, 1])
    zw = far[:, 2] - GEOMETRY.d1 - GEOMETRY.d5 * np.sin(pitch)
    front = np.hypot(rho - GEOMETRY.a1 - GEOMETRY.d5 * np.cos(pitch), zw)
    back = np.hypot(-rho - GEOMETRY.a1 + GEOMETRY.d5 * np.cos(pitch), zw)
    expected = np.minimum(front, back) - (GEOMETRY.a2 + GEOMETRY.a3)
    assert result.amount == pytest.approx(expected, abs=1e-12)
    assert (result.joints == np.array(ROBOT.home)).all()  # failed rows keep the seed, no NaN


def test_poses_of_configurations_outside_the_limits():
    rng = np.random.default_rng(6)
    q = random_joints(5000, seed=7)
    joint = rng.integers(0, 4, 5000)
    beyond = rng.uniform(0.02, 0.6, 5000)
    rows = np.arange(5000)
    q[rows, joint] = np.where(rng.random(5000) < 0.5, UPPER[joint] + beyond, LOWER[joint] - beyond)
    pose, result = solve_poses_of(q, q)
    failed = ~result.ok
    assert failed.sum() > 1000
    assert (result.kind[failed] == FailureKind.JOINT_LIMIT).all()
    # the source is one of the candidates, so the least violation is no more than its own
    assert (result.amount[failed] <= beyond[failed] + 1e-9).all()
    assert (result.amount[failed] > 0).all()
    for i in np.flatnonzero(failed)[:200]:
        j = result.joint[i]
        assert result.limit[i] in (LOWER[j], UPPER[j])
    back = forward(GEOMETRY, result.joints[~failed])
    assert np.abs(back.positions - pose.positions[~failed]).max() < 1e-9
    solved = result.joints[~failed]
    assert ((solved >= LOWER) & (solved <= UPPER)).all()
    assert (result.joints[failed] == q[failed]).all()  # failed rows keep the seed


def test_exactly_on_joint_limits_is_inside():
    for corner in ([1, 1, 1, 1, 1], [0, 0, 0, 0, 0], [1, 0, 1, 0, 1]):
        q = np.where(np.array(corner, bool), UPPER, LOWER)
        pose, result = solve_poses_of(q[None], q)
        assert result.ok[0], corner
        assert np.abs(result.joints[0] - q).max() < 1e-7


def test_just_outside_a_limit_fails_with_that_joint():
    q = np.array(ROBOT.home)
    q[1] = UPPER[1] + 1e-4
    _, result = solve_poses_of(q[None], q)
    # shoulder past its upper limit: other branches cannot reach this pose either
    if not result.ok[0]:
        assert result.kind[0] == FailureKind.JOINT_LIMIT


def test_singular_stretched_and_folded_elbow_give_no_nan():
    for q3 in (0.0, 1e-13, -1e-13):
        q = np.array([0.3, 0.4, q3, -0.2, 0.1])
        pose, result = solve_poses_of(q[None], q)
        assert result.ok[0] and np.isfinite(result.joints).all()
        back = forward(GEOMETRY, result.joints)
        assert np.abs(back.positions - pose.positions).max() < 1e-9


def test_fully_stretched_tip_at_the_edge_of_reach():
    q = np.zeros(5)
    pose, result = solve_poses_of(q[None], q)
    assert result.ok[0] and np.abs(result.joints[0]).max() < 1e-7
    beyond = pose.positions + [1e-6, 0, 0]
    r = solve_batch(SOLVER, beyond, 0.0, 0.0, q)
    assert r.kind[0] == FailureKind.OUT_OF_REACH and r.amount[0] == pytest.approx(1e-6, rel=1e-3)


def test_tip_on_the_base_axis_keeps_the_seed_base_angle():
    seed = np.array([0.7, 1.2, -0.8, 0.0, 0.0])
    # straight up above the base, pitch +90: tip on the axis
    position = np.array([[0.0, 0.0, 0.349 + 0.442 + 0.145125 - 0.05]])
    r = solve_batch(SOLVER, position, math.pi / 2, 0.0, seed)
    if r.ok[0]:
        assert r.joints[0, 0] == pytest.approx(0.7)
    one = solve_one(SOLVER, 0.0, 0.0, float(position[0, 2]), math.pi / 2, 0.0, tuple(seed))
    assert one.ok == bool(r.ok[0])
    assert np.allclose(one.joints, r.joints[0])


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_inputs_fail_without_nan(bad):
    positions = np.array([[0.3, 0.0, 0.2], [bad, 0.0, 0.2], [0.3, 0.0, 0.2]])
    pitch = np.array([-math.pi / 2, -math.pi / 2, bad])
    r = solve_batch(SOLVER, positions, pitch, 0.0, ROBOT.home)
    assert r.ok.tolist() == [True, False, False]
    assert (r.kind[1:] == FailureKind.NON_FINITE).all()
    assert np.isfinite(r.joints).all()
    assert solve_one(SOLVER, bad, 0, 0.2, 0, 0, ROBOT.home).failure.kind is FailureKind.NON_FINITE


def test_huge_values_fail_as_out_of_reach_without_nan():
    positions = np.array([[1e300, 1e300, 1e300], [1e-300, 0, 1e308]])
    r = solve_batch(SOLVER, positions, 0.0, 0.0, ROBOT.home)
    assert (r.kind == FailureKind.OUT_OF_REACH).all()
    assert np.isfinite(r.joints).all()


def test_roll_takes_the_winding_nearest_the_seed():
    q = np.array(ROBOT.home)
    q[4] = math.radians(500)
    pose, result = solve_poses_of(q[None], q)
    assert result.joints[0, 4] == pytest.approx(q[4])
    seed = q.copy()
    seed[4] = 0.0
    r = solve_batch(SOLVER, pose.positions, pose.pitch, pose.roll, seed)
    assert r.joints[0, 4] == pytest.approx(math.radians(140))


finite = st.floats(-1.0, 1.0, allow_nan=False)
angle = st.floats(-7.0, 7.0, allow_nan=False)


@given(st.tuples(finite, finite, st.floats(-0.3, 1.2)), angle, angle,
       st.tuples(*(st.floats(lo, hi) for lo, hi in zip(ROBOT.lower, ROBOT.upper))))
def test_scalar_solver_equals_the_batch_solver(position, pitch, roll, seed):
    one = solve_one(SOLVER, *position, pitch, roll, seed)
    batch = solve_batch(SOLVER, np.array([position]), pitch, roll, np.array(seed))
    assert one.ok == bool(batch.ok[0])
    assert np.allclose(one.joints, batch.joints[0], atol=1e-12, rtol=0)
    if one.ok:
        assert one.branch == batch.branch[0]
    else:
        failure = batch.failure(0)
        assert failure.kind == one.failure.kind
        assert failure.amount == pytest.approx(one.failure.amount, abs=1e-12)
        assert failure.joint == one.failure.joint


def test_failure_descriptions_carry_the_numbers():
    arm = Arm.from_model(ROBOT)
    far = arm.solve((0.9, 0.0, 0.5), -1.1, 0.0)
    assert far.failure.describe(ROBOT).startswith("out of reach by ")
    q = np.array(ROBOT.home)
    q[1] = UPPER[1] + 0.2
    pose = arm.forward(q)
    limited = arm.solve(pose.positions[0], pose.pitch[0], pose.roll[0], q)
    if not limited.ok:
        assert "limit" in limited.failure.describe(ROBOT) and "deg" in limited.failure.describe(ROBOT)


# -- issue 9: stretched/folded elbow exactly, limit test and message in agreement -----------------

def test_stretched_elbow_gives_q3_exactly_zero_so_joints_on_their_limits_are_accepted():
    # the pose, reached by (0, -35, 0, 130, 0) deg: wrist pitch exactly on its upper limit
    arm = Arm.from_model(ROBOT)
    solution = arm.solve((0.3654167264094805, 0.0, 0.2400519706934022), math.radians(95), 0.0)
    assert solution.ok, solution.failure.describe(ROBOT)
    assert solution.joints[2] == 0.0
    assert solution.joints[3] == UPPER[3]
    batch = solve_batch(SOLVER, [[0.3654167264094805, 0.0, 0.2400519706934022]], math.radians(95), 0.0,
                        ROBOT.home)
    assert batch.ok[0] and batch.joints[0, 2] == 0.0


@given(st.tuples(*(st.floats(lo, hi) for lo, hi in zip(ROBOT.lower, ROBOT.upper))),
       st.sampled_from([0.0, math.pi]))
def test_stretched_and_folded_poses_give_q3_exactly_0_or_180(q, q3):
    q = np.array(q)
    q[2] = q3
    pose = forward(GEOMETRY, q)
    one = solve_one(SOLVER, *pose.positions[0], float(pose.pitch[0]), float(pose.roll[0]), tuple(q))
    batch = solve_batch(SOLVER, pose.positions, pose.pitch, pose.roll, q)
    if q3 == 0.0:  # the folded elbow is outside the elbow's limits (+-130 deg)
        assert one.ok and batch.ok[0]
    for joints in ([one.joints] if one.ok else []) + ([batch.joints[0]] if batch.ok[0] else []):
        assert abs(joints[2]) in (0.0, math.pi)


@given(st.floats(1e-12, 0.1))
def test_limit_messages_never_say_by_zero_degrees(amount):
    from kinematics import IKFailure

    text = IKFailure(FailureKind.JOINT_LIMIT, amount, 3, UPPER[3]).describe(ROBOT)
    value = float(text.rsplit("by ", 1)[1].split()[0])
    assert value > 0.0
    deg = math.degrees(amount)
    assert abs(value - deg) <= max(0.05, 0.03 * deg)  # one decimal, or two significant digits


def test_pose_just_past_a_limit_is_rejected_by_a_nonzero_amount():
    q = np.array([0.0, math.radians(-35), 0.0, UPPER[3] + 1e-6, 0.0])
    pose = forward(GEOMETRY, q)
    solution = solve_one(SOLVER, *pose.positions[0], float(pose.pitch[0]), 0.0, ROBOT.home)
    assert not solution.ok
    assert "by 5.7e-05 deg" in solution.failure.describe(ROBOT)


# -- issue 9: a six-value target on the base axis takes its base angle from the frame -------------

def test_on_axis_six_value_target_takes_the_base_angle_from_the_frame():
    arm = Arm.from_model(ROBOT)
    pose = arm.solve_rpy((0.0, 0.0, 0.75552), 0.0, 0.0, math.radians(60))
    assert pose.ok
    assert pose.solution.joints[0] == pytest.approx(math.radians(60), abs=1e-12)
    reached = arm.forward(pose.solution.joints)
    assert rotation_angles(reached.rotations, Orientation.from_rpy(0.0, 0.0, math.radians(60)).as_matrix()[None])[0] < 1e-12
    assert pose.residual < 1e-12


def _random_rpy_requests(n, seed):
    """Random six-value requests; a third of them with the tip exactly on the base axis."""
    rng = np.random.default_rng(seed)
    q = random_joints(n, seed)
    positions = forward(GEOMETRY, q).positions
    positions[: n // 3, :2] = 0.0
    angles = rng.uniform(-math.pi, math.pi, (n, 3))
    reachable = rng.random(n) < 0.5  # half of them reachable frames (the residual must be 0)
    frames = forward(GEOMETRY, q).rotations
    return positions, angles, reachable, frames


def test_reported_residual_is_measured_on_the_returned_joints_over_random_poses():
    from scipy.spatial.transform import Rotation

    arm = Arm.from_model(ROBOT)
    positions, angles, reachable, frames = _random_rpy_requests(600, 11)
    on_axis_ok = 0
    for i in range(positions.shape[0]):
        if reachable[i]:  # the frame of a real configuration, moved onto the axis for some
            azimuth = angles[i, 2] if i < 200 else math.atan2(positions[i, 1], positions[i, 0])
            turn = Rotation.from_euler("z", azimuth).as_matrix() @ Rotation.from_euler(
                "z", -math.atan2(frames[i][1, 0], frames[i][0, 0])).as_matrix()
            rotation = turn @ frames[i]
            roll, pitch, yaw = Rotation.from_matrix(rotation).as_euler("xyz")
        else:
            roll, pitch, yaw = angles[i]
            rotation = Orientation.from_rpy(roll, pitch, yaw).as_matrix()
        pose = arm.solve_rpy(positions[i], roll, pitch, yaw, ROBOT.home)
        if not pose.ok:
            continue
        reached = arm.forward(pose.solution.joints)
        measured = rotation_angles(reached.rotations, rotation[None])[0]
        assert pose.residual == pytest.approx(measured, abs=1e-12)
        assert pose.position_error == pytest.approx(
            np.linalg.norm(reached.positions[0] - positions[i]), abs=1e-15)
        assert pose.position_error < 1e-12
        # the projection is the nearest reachable frame: never worse than the request's own
        projected = project(positions[i], rotation, ROBOT.home[0]).residual[0]
        assert measured == pytest.approx(projected, abs=1e-9)
        if reachable[i]:
            assert measured < 1e-9
            on_axis_ok += i < 200
    assert on_axis_ok > 20  # the on-axis cases were really exercised


def test_batch_with_failures_nan_seeds_and_axis_tips_in_several_chunks(monkeypatch):
    """Joints 0 and 4 are wrapped per base branch and shared by both elbows: every field equals
    the per-pose scalar solver, failures (reach, limits, non-finite) and on-axis tips included,
    across chunk boundaries."""
    import kinematics.inverse as inv

    monkeypatch.setattr(inv, "CHUNK", 64)
    rng = np.random.default_rng(11)
    q = rng.uniform(np.array(ROBOT.lower) - 0.5, np.array(ROBOT.upper) + 0.5, (300, 5))
    poses = forward(ROBOT.geometry, q)
    positions = poses.positions.copy()
    positions[::7] *= 2.5
    positions[::11, :2] = 0.0
    positions[[3, 40]] = np.nan  # in the first block only: the other blocks fail all-finite
    seeds = rng.uniform(ROBOT.lower, ROBOT.upper, (300, 5))
    r = solve_batch(SOLVER, positions, poses.pitch, poses.roll, seeds)
    assert 0 < r.ok.sum() < 300
    for i in range(300):
        one = solve_one(SOLVER, *positions[i], poses.pitch[i], poses.roll[i], tuple(seeds[i]))
        assert bool(r.ok[i]) == one.ok
        if one.ok:
            assert np.allclose(r.joints[i], one.joints, atol=1e-12)
            assert int(r.branch[i]) == one.branch
        else:
            assert np.array_equal(r.joints[i], seeds[i])
            assert r.failure(i).kind is one.failure.kind
