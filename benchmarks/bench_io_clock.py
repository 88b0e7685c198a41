"""What a scenario costs the interpreter: timing the emitted program at every I/O statement.

Run: python benchmarks/bench_io_clock.py [--passes N] [--every K]
A REPEAT of N passes (MOVEJ, MOVES, DELAY, HOME) asked for its program time every K
instructions, as an InputsOracle is when a loop pass has a WAIT: ProgramClock with its memo,
without it (every stretch planned), and the full check of the same program for scale. Best of
several repeats (the machine is shared and noisy).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from timing import best_of  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--passes", type=int, default=200)
    parser.add_argument("--every", type=int, default=4)
    args = parser.parse_args()
    from kinematics import load_robot
    from lang.compiler import compile_source
    from runtime.interpreter.input_oracle import ProgramClock
    from runtime.motion.check import check_compiled

    robot = load_robot(None)
    body = (f"REPEAT {args.passes}\n  MOVEJ JOINTS(30, 90, -90, -60, 0)\n"
            "  MOVES XYZPR(300, 0, 200, -90, 0) SPEED 100 mm/s\n  DELAY 0.1 s\n  HOME\nEND\n")
    result = compile_source(body, "bench.robot")
    instructions = result.program.instructions

    def clock(memo: bool):
        c = ProgramClock(robot)
        if not memo:
            c._memo = _Forgetful()
        for k in range(0, len(instructions) + 1, args.every):
            c.seconds(instructions[:k])
        return c

    full = best_of(3, lambda: check_compiled(result, robot))
    with_memo = best_of(3, lambda: clock(True))
    without = best_of(1, lambda: clock(False))
    calls = len(range(0, len(instructions) + 1, args.every))
    print(f"{len(instructions)} instructions, {calls} clock calls (one per {args.every})")
    print(f"full check of the program      {full:8.3f} s")
    print(f"ProgramClock, memo             {with_memo:8.3f} s")
    print(f"ProgramClock, every stretch    {without:8.3f} s")


class _Forgetful(dict):
    """A memo that keeps nothing (to time every stretch)."""

    def __setitem__(self, key, value) -> None:
        return None


if __name__ == "__main__":
    main()
