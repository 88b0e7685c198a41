"""Discrete PID, one per joint, at the controller period (plain Python on a few scalars).

For each joint, with error e_k = r_k − y_k at sample k and period T:

    P_k = kp · e_k
    I_k = clamp(I_{k−1} + ki · T · e_k, ±integral_limit)      (backward Euler)
    D_k = a · D_{k−1} + (1 − a) · (y_k − y_{k−1}) / T,  a = tf / (tf + T)
    u_k = sat(ff_k + P_k + I_k − kd · D_k, ±u_max)

The derivative acts on the measurement (no kick when the reference steps) through a first-order
filter of time constant tf (backward Euler of s / (tf·s + 1)). Anti-windup by conditional
integration: while the output saturates and the error would push it further into saturation,
the integral keeps its last value. In z-transforms (what tests/sim compares against):
I(z) = ki·T·z/(z − 1)·E(z) and D(z) = (1 − a)/T·(z − 1)/(z − a)·Y(z).

Plain Python lists: for five joints this is several times faster than numpy, whose per-call
overhead dominates arrays this small (benchmarks/bench_sim.py measures both).

`PidBank.update` is the PID one sample at a time, as written above. The simulator runs the same
arithmetic written out per arm by runtime.sim.control_loop (state and gains in local variables
for a block of periods); tests/sim/test_control_loop.py holds the two equal float for float.
"""

from __future__ import annotations

import math
from math import floor
from typing import Sequence

from .control_loop import JointGains


class PidBank:
    """PIDs for n joints. Gains are `kinematics.robot.PidGains`; `limits` the output bound (V)."""

    __slots__ = ("period", "anti_windup", "_kp", "_kiT", "_kd", "_a", "_ilim", "_umax", "_joints",
                 "_inv_t", "_integral", "_deriv", "_prev", "saturated")

    def __init__(self, gains: Sequence, limits: Sequence[float], period: float,
                 anti_windup: bool = True, encoder_counts: Sequence[float] | None = None):
        """With `encoder_counts` (counts per rad, per joint), `update` takes the true joint angles
        and reads each through its encoder, y = floor(q·counts + 0.5) / counts, inside the joint
        loop (one pass instead of a second list a period); without, it takes measured angles."""
        if not (period > 0 and math.isfinite(period)):
            raise ValueError(f"controller period must be > 0 s, got {period!r}")
        self.period = period
        self.anti_windup = anti_windup
        self._kp = [g.kp for g in gains]
        self._kiT = [g.ki * period for g in gains]
        self._kd = [g.kd for g in gains]
        self._a = [g.derivative_filter / (g.derivative_filter + period) for g in gains]
        self._ilim = [g.integral_limit for g in gains]
        self._umax = [float(u) for u in limits]
        counts = [0.0] * len(self._kp) if encoder_counts is None else [float(c) for c in encoder_counts]
        # per joint (kp, ki·T, kd, a, 1 − a, integral limit, output limit, encoder counts or 0):
        # one tuple unpack a joint in `update` instead of eight list lookups
        self._joints = tuple(zip(self._kp, self._kiT, self._kd, self._a, [1.0 - a for a in self._a],
                                 self._ilim, self._umax, counts))
        self._inv_t = 1.0 / period
        n = len(self._kp)
        self._integral = [0.0] * n
        self._deriv = [0.0] * n
        self._prev = [0.0] * n
        self.saturated = [False] * n

    def reset(self, measured: Sequence[float], integral: Sequence[float] | None = None) -> None:
        n = len(self._kp)
        self._prev = [float(y) for y in measured]
        self._deriv = [0.0] * n
        self._integral = [0.0] * n if integral is None else [float(v) for v in integral]
        self.saturated = [False] * n

    @property
    def integral(self) -> tuple[float, ...]:
        return tuple(self._integral)

    @property
    def inv_period(self) -> float:
        return self._inv_t

    def joint_gains(self) -> tuple[JointGains, ...]:
        """Each joint's coefficients as `update` uses them (for runtime.sim.control_loop)."""
        return tuple(JointGains(*joint) for joint in self._joints)

    def state_lists(self) -> tuple[list[float], list[float], list[float], list[bool]]:
        """The live state (integral, filtered derivative, last reading, saturated), per joint:
        the generated control loop reads and writes these lists, so `update` and it take turns."""
        return self._integral, self._deriv, self._prev, self.saturated

    def update(self, reference: Sequence[float], measured: Sequence[float],
               feedforward: Sequence[float] | None = None) -> list[float]:
        """One controller sample: the saturated outputs (V)."""
        inv_t = self._inv_t
        anti_windup = self.anti_windup
        out = []
        integral, deriv, prev, saturated = self._integral, self._deriv, self._prev, self.saturated
        i = 0
        for kp, kiT, kd, a, b, lim, umax, counts in self._joints:
            y = measured[i]
            if counts:
                y = floor(y * counts + 0.5) / counts
            e = reference[i] - y
            d = a * deriv[i] + b * (y - prev[i]) * inv_t
            deriv[i] = d
            prev[i] = y
            new_i = integral[i] + kiT * e
            if new_i > lim:
                new_i = lim
            elif new_i < -lim:
                new_i = -lim
            base = kp * e - kd * d
            if feedforward is not None:
                base += feedforward[i]
            u = base + new_i
            if u > umax or u < -umax:
                saturated[i] = True
                if anti_windup and (u > umax) == (e > 0) and e != 0:
                    u = base + integral[i]  # freeze the integral: it would wind further
                else:
                    integral[i] = new_i
                u = umax if u > umax else (-umax if u < -umax else u)
            else:
                saturated[i] = False
                integral[i] = new_i
            out.append(u)
            i += 1
        return out
