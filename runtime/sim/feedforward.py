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

FRICTION_SPEED = 1e-3  # rad/s: below this the friction feedforward fades linearly to zero


class Feedforward:
    def __init__(self, model, robot, period: float):
        import mujoco

        self._mujoco = mujoco
        self._model = model
        # constraints off: joint limits and friction loss would answer qacc with contact forces
        model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        self._data = mujoco.MjData(model)
        self._half = period / 2.0
        self._eighth_t2 = period * period / 8.0
        self._friction = [j.dynamics.friction for j in robot.joints]
        self._emf = [j.motor.joint_emf_damping for j in robot.joints]
        self._inv_gain = [1.0 / j.motor.joint_torque_per_volt for j in robot.joints]
        self._kd = [j.pid.kd for j in robot.joints]

    def reset(self) -> None:
        """No state between samples (kept for symmetry with the PID)."""

    def torque(self, q, qd, qdd) -> list[float]:
        """Inverse dynamics of the reference at mid-period, without friction (N·m)."""
        h, h2 = self._half, self._eighth_t2
        d = self._data
        d.qpos[:] = [q[i] + qd[i] * h + qdd[i] * h2 for i in range(len(q))]
        d.qvel[:] = [qd[i] + qdd[i] * h for i in range(len(q))]
        d.qacc[:] = qdd
        self._mujoco.mj_inverse(self._model, d)
        return d.qfrc_inverse.tolist()

    def volts(self, q, qd, qdd) -> list[float]:
        tau = self.torque(q, qd, qdd)
        h = self._half
        out = []
        for i in range(len(tau)):
            v = qd[i] + qdd[i] * h
            s = v / FRICTION_SPEED
            friction = self._friction[i] * (1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
            out.append((tau[i] + friction + self._emf[i] * v) * self._inv_gain[i] + self._kd[i] * qd[i])
        return out
