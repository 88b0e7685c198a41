"""Model-based feedforward: the voltage that makes the motor give the torque the plan needs.

The torque comes from MuJoCo's inverse dynamics of the reference (`mj_inverse` with qpos, qvel,
qacc = the reference): inertia with the reflected rotor inertia, Coriolis and centrifugal terms,
gravity, joint damping. Coulomb friction is added as friction · sign(q̇_ref), fading linearly to zero
below `FRICTION_SPEED` (at rest the PID integral holds whatever static friction leaves). The voltage then inverts the motor's
torque-speed line at the reference speed: V = (τ + B_emf · q̇_ref) / (gear · η · k_t/R).

The reference is taken at the middle of the control period (q + q̇·T/2 + q̈·T²/8, q̇ + q̈·T/2):
the voltage is held for the whole period, so the mid-point is its best single value.
At rest the feedforward is pure gravity compensation at the reference pose.

The PID's derivative acts on the measured speed, so during a move it brakes by kd·q̇; with the
feedforward on, kd·q̇_ref is added as well, which turns that term into damping of the speed
error kd·(q̇_ref − q̇) (no kick: the planned speed is continuous).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from kinematics.robot import RobotModel

FRICTION_SPEED = 1e-3  # rad/s: below this the friction feedforward fades linearly to zero


class Feedforward:
    def __init__(self, model, robot: RobotModel, period: float, data=None):
        """`data`: an MjData of a model of the same sizes to compute in (its state is then
        overwritten by every call), by default one of its own."""
        import mujoco

        self._mujoco = mujoco
        self._model = model
        # constraints off: joint limits and friction loss would answer qacc with contact forces
        # (a shared model, mjcf.compiled_model(constraints=False), has them off already and is
        # not written to)
        off = int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        if not model.opt.disableflags & off:
            model.opt.disableflags |= off
        self._data = mujoco.MjData(model) if data is None else data
        self._half = period / 2.0
        self._eighth_t2 = period * period / 8.0
        from .mjcf import simulated_joints

        tables = simulated_joints(robot)
        self._friction = [t.dynamics.friction for t in tables]
        self._emf = [t.motor.joint_emf_damping for t in tables]
        self._inv_gain = [1.0 / t.motor.joint_torque_per_volt for t in tables]
        self._kd = [t.pid.kd for t in tables]

    def reset(self) -> None:
        """No state between samples (kept for symmetry with the PID)."""

    def torque(self, q, qd, qdd) -> np.ndarray:
        """Inverse dynamics of each reference row at mid-period, without friction (N·m).

        The mid-period states are computed for the whole block in numpy (the same operations,
        element by element, as on floats); only `mj_inverse` runs per row, each row's state
        copied into MjData as bytes (no array views a row) and the forces out the same way. A
        row whose state is the previous row's, bit for bit (the arm held at rest: DELAY, OPEN,
        CLOSE, a FINE wait), has that row's forces: `mj_inverse` is a function of qpos, qvel and
        qacc alone here (no constraints, no sensors), so the call is not repeated."""
        q, qd, qdd = (np.asarray(x, dtype=float).reshape(-1, len(self._kd)) for x in (q, qd, qdd))
        h, h2 = self._half, self._eighth_t2
        n, dof = q.shape
        # one C-ordered (rows, 3 dof) table of the states, for the row bytes and the comparison
        state = np.empty((n, 3 * dof))
        state[:, :dof] = q + qd * h + qdd * h2
        state[:, dof:2 * dof] = qd + qdd * h
        state[:, 2 * dof:] = qdd
        bits = state.view(np.int64)
        fresh = np.empty(n, dtype=bool)
        fresh[:1] = True
        np.not_equal(bits[1:], bits[:-1]).any(axis=1, out=fresh[1:])
        d, model, inverse = self._data, self._model, self._mujoco.mj_inverse
        qpos, qvel, qacc = (memoryview(x).cast("B") for x in (d.qpos, d.qvel, d.qacc))
        force = memoryview(d.qfrc_inverse)
        rows = state.data.cast("B")
        size = qpos.nbytes
        out = bytearray()
        for start in np.flatnonzero(fresh).tolist():
            start *= 3 * size
            qpos[:] = rows[start:start + size]
            qvel[:] = rows[start + size:start + 2 * size]
            qacc[:] = rows[start + 2 * size:start + 3 * size]
            inverse(model, d)
            out += force
        forces = np.frombuffer(out, dtype=np.float64).reshape(-1, dof)
        return forces if forces.shape[0] == n else forces[np.cumsum(fresh) - 1]

    def volts_block(self, q, qd, qdd) -> list[list[float]]:
        """The feedforward voltage of each reference row (rows of q, q̇, q̈ in rad, rad/s, rad/s²)."""
        q, qd, qdd = (np.asarray(x, dtype=float).reshape(-1, len(self._kd)) for x in (q, qd, qdd))
        tau = self.torque(q, qd, qdd)
        v = qd + qdd * self._half
        friction = np.asarray(self._friction) * np.clip(v / FRICTION_SPEED, -1.0, 1.0)
        volts = ((tau + friction + np.asarray(self._emf) * v) * np.asarray(self._inv_gain)
                 + np.asarray(self._kd) * qd)
        return volts.tolist()

    def volts(self, q, qd, qdd) -> list[float]:
        """The feedforward voltage for one reference (V per joint): `volts_block` of one row, in
        plain floats (the same operations in the same order, so the same volts; the controller
        asks once a period, where numpy's per-call cost is most of the work)."""
        h, h2 = self._half, self._eighth_t2
        q, qd, qdd = ([float(x) for x in values] for values in (q, qd, qdd))
        d = self._data
        d.qpos[:] = [a + b * h + c * h2 for a, b, c in zip(q, qd, qdd)]
        v = [b + c * h for b, c in zip(qd, qdd)]
        d.qvel[:] = v
        d.qacc[:] = qdd
        self._mujoco.mj_inverse(self._model, d)
        return [(tau + f * max(-1.0, min(1.0, s / FRICTION_SPEED)) + emf * s) * inv + kd * b
                for tau, f, s, emf, inv, kd, b in zip(d.qfrc_inverse.tolist(), self._friction, v, self._emf,
                                                      self._inv_gain, self._kd, qd)]
