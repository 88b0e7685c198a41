"""The speed ramp for pause, stop and resume: time-scaling along the path, inside accel limits.

The setpoint is q(τ) with τ advancing at rate r = dτ/dt in [0, 1], so the arm stays on the
programmed path (a MOVES line stays a line while it slows). Its acceleration is
q''(τ) r² + q'(τ) ṙ; each tick ṙ is chosen as fast as every joint's |acceleration| <= its
limit allows (ṙ = 0 always fits: the plan itself is inside the limits), and no faster than a
full ramp in `min_ramp` seconds, which keeps the stop gentle when a joint is nearly at rest.
"""

from __future__ import annotations

import numpy as np

MIN_RAMP = 0.1  # s: the shortest ramp from full speed to rest (or back)


def ramp_rate(dq: np.ndarray, ddq: np.ndarray, rate: float, target: float,
              max_accel: np.ndarray, min_ramp: float = MIN_RAMP,
              previous: float | None = None) -> float:
    """ṙ towards `target` (0 or 1) for joints at q'(τ) = dq, q''(τ) = ddq.

    With `previous` (the ṙ of the last tick) the bound is on what the arm is sent: sampled once
    per tick, the setpoints' second difference is q'' r² + q' (ṙ_prev + ṙ) / 2, so the mean of
    the two must lie in the continuous bound (without it the samples overshot the limits by up
    to 6 % where the bound takes over from the ramp cap: tests/controller/test_ramp_sampled.py).
    """
    cap = 1.0 / min_ramp
    base = ddq * rate * rate
    moving = np.abs(dq) > 1e-12
    if not np.any(moving):
        return -cap if target < rate else cap
    a = (-max_accel[moving] - base[moving]) / dq[moving]
    b = (max_accel[moving] - base[moving]) / dq[moving]
    low = float(np.max(np.minimum(a, b)))
    high = float(np.min(np.maximum(a, b)))
    if previous is not None:
        low, high = 2.0 * low - previous, 2.0 * high - previous
    if previous is not None:  # ṙ may have to swing past 0 for the pair's mean to fit
        return min(max(low, -cap), cap) if target < rate else max(min(high, cap), -cap)
    if target < rate:
        return min(max(low, -cap), 0.0)
    return max(min(high, cap), 0.0)


def advance(rate: float, rate_dot: float, target: float, dt: float) -> tuple[float, float]:
    """(new rate, τ advance) over one period, never overshooting the target."""
    new = rate + rate_dot * dt
    # clamp at the target on the side we come from (ṙ = 0 while slowing means "hold the rate
    # this tick", not "jump to the target": that jump made the samples overshoot the limits)
    new = max(new, target) if target < rate else min(new, target)
    new = min(max(new, 0.0), 1.0)
    return new, 0.5 * (rate + new) * dt
