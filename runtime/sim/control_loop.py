"""The simulator's hot loop written out for one arm: encoders, PID, motor voltages and MuJoCo
stepping for a block of controller periods, as the source of one Python function.

`PidBank.update` is the PID as specified: a loop over the joints with the state in lists. Called
once a period between `mj_step` calls, that loop, its list indexing and the list-to-array copy
of the voltages into `data.ctrl` cost about a tenth of a period's physics. Here the same
arithmetic, operation for operation in the same order (so the same floats, bit for bit: see
tests/sim/test_control_loop.py), is written out for n joints: each joint's gains, integral,
filtered derivative and last reading are local variables for the whole block, the voltages go
into `data.ctrl` with one `struct.pack_into` and the joint speeds are recorded as raw bytes.
That halves the loop's time outside `mj_step` (benchmarks/peers.py, "control loop only").

Like `dataclasses` and `namedtuple`, the function is made with `exec` from text built here; the
text depends only on the number of joints, which of them have encoders, anti-windup and
feedforward (never on a gain's value), so it is compiled once per shape (`source(...)` returns it).
"""

from __future__ import annotations

import functools
import math
import struct
from dataclasses import dataclass
from typing import Any, Callable, Sequence


@dataclass(frozen=True)
class JointGains:
    """One joint's PID as `PidBank` holds it: kp, ki·T, kd, the derivative filter's a and 1 − a,
    the integral limit, the output limit (V) and the encoder's counts per rad (0: ideal)."""

    kp: float
    ki_t: float
    kd: float
    a: float
    b: float
    integral_limit: float
    output_limit: float
    counts: float


#: the per-joint locals `run` unpacks from its `gains` argument, in this order (see `gains_row`)
GAIN_NAMES = ("kp", "kt", "kd", "a", "b", "il", "nil", "um", "num", "c")


def gains_row(joints: Sequence[JointGains]) -> tuple[float, ...]:
    """The `gains` argument of `run`: per joint kp, ki·T, kd, a, b, ±integral limit, ±output
    limit, counts (the negated limits are exact, as `-x` is in `PidBank.update`)."""
    out: list[float] = []
    for g in joints:
        out += (g.kp, g.ki_t, g.kd, g.a, g.b, g.integral_limit, -g.integral_limit, g.output_limit,
                -g.output_limit, g.counts)
    return tuple(float(x) for x in out)


def source(quantized: Sequence[bool], anti_windup: bool, feedforward: bool) -> str:
    """The text of `run(gains, inv_t, refs, ffs, q, integral, deriv, prev, saturated, ctrl, step,
    model, data, nstep, qpos, qpos_bytes, qvel_bytes)` for one joint per entry of `quantized`
    (True: the joint reads an encoder). One period per reference (and feedforward row, with
    `feedforward`), from the true joint angles `q` (a list); the PID state lists are read at the
    start and written back at the end. `ctrl`, `qpos_bytes` and `qvel_bytes` are memoryviews of
    MjData's arrays. Returns (true joints after each period, joint speeds, held voltages: bytes
    of float64 each, the last true joints as a list)."""
    n = len(quantized)
    if n < 1:
        raise ValueError("the control loop needs at least one joint")

    def names(prefix: str) -> str:
        return ", ".join(f"{prefix}{k}" for k in range(n)) + ("," if n == 1 else "")

    gains = ", ".join(f"{name}{k}" for k in range(n) for name in GAIN_NAMES)
    us = names("u")
    body = [
        "def run(gains, it, refs, ffs, q, integral, deriv, prev, saturated, ctrl, step, model, data,",
        "        nstep, qpos, qpos_bytes, qvel_bytes):",
        f"    {gains}, = gains",
        f"    {names('i')} = integral",
        f"    {names('d')} = deriv",
        f"    {names('p')} = prev",
        f"    {names('s')} = saturated",
        "    out_q, out_qd, out_u = bytearray(), bytearray(), bytearray()",
        "    tolist = qpos.tolist",
        "    for r, f in zip(refs, ffs):" if feedforward else "    for r in refs:",
        f"        {names('r')} = r",
        f"        {names('y')} = q",
    ]
    if feedforward:
        body.append(f"        {names('f')} = f")
    for k, encoder in enumerate(quantized):
        lines = []
        if encoder:  # the nearest count
            lines.append(f"y{k} = floor(y{k} * c{k} + 0.5) / c{k}")
        lines += [
            f"e = r{k} - y{k}",
            f"d{k} = a{k} * d{k} + b{k} * (y{k} - p{k}) * it",
            f"p{k} = y{k}",
            f"n = i{k} + kt{k} * e",
            f"if n > il{k}:",
            f"    n = il{k}",
            f"elif n < nil{k}:",
            f"    n = nil{k}",
            f"base = kp{k} * e - kd{k} * d{k}",
        ]
        if feedforward:
            lines.append(f"base += f{k}")
        lines += [
            f"u{k} = base + n",
            f"if u{k} > um{k} or u{k} < num{k}:",
            f"    s{k} = True",
        ]
        if anti_windup:  # freeze the integral while it would wind further
            lines += [
                f"    if (u{k} > um{k}) == (e > 0) and e != 0:",
                f"        u{k} = base + i{k}",
                "    else:",
                f"        i{k} = n",
            ]
        else:
            lines.append(f"    i{k} = n")
        lines += [
            f"    u{k} = um{k} if u{k} > um{k} else (num{k} if u{k} < num{k} else u{k})",
            "else:",
            f"    s{k} = False",
            f"    i{k} = n",
        ]
        body += ["        " + line for line in lines]
    body += [
        f"        pack(ctrl, 0, {us})",
        "        out_u += ctrl",
        "        step(model, data, nstep)",
        "        q = tolist()",
        "        out_q += qpos_bytes",
        "        out_qd += qvel_bytes",
        f"    integral[:] = ({names('i')})",
        f"    deriv[:] = ({names('d')})",
        f"    prev[:] = ({names('p')})",
        f"    saturated[:] = ({names('s')})",
        "    return out_q, out_qd, out_u, q",
    ]
    return "\n".join(body) + "\n"


@functools.lru_cache(maxsize=16)
def _compiled(quantized: tuple[bool, ...], anti_windup: bool, feedforward: bool) -> Callable:
    pack = struct.Struct(f"{len(quantized)}d").pack_into
    namespace: dict[str, Any] = {"floor": math.floor, "pack": pack}
    exec(compile(source(quantized, anti_windup, feedforward), "<robolang control loop>", "exec"),
         namespace)
    return namespace["run"]


def compile_loop(joints: Sequence[JointGains], anti_windup: bool, feedforward: bool) -> Callable:
    """`run` for these joints (compiled once per shape): call it with `gains_row(joints)`."""
    return _compiled(tuple(bool(g.counts) for g in joints), bool(anti_windup), bool(feedforward))
