"""The language phase alone (lang.compiler.compile_source) in this tree and another, paired.

Run: python benchmarks/compile_against.py OTHER_TREE [--rounds 12] [--shape flat|structured|parse]
One long-lived worker process per tree (its own code: PYTHONPATH is set to the tree), asked in
turn, this tree first in odd rounds, to compile benchmarks/bench_check.generate(10000) (`flat`)
or generate_structured(6000) (`structured`), or only to parse the flat one (`parse`), with the
CLI's collector settings; prints each side's CPU time and the median ratio with its spread,
with the machine's speed (benchmarks/timing.machine_speed). Pairing round by round holds the
ratio while the shared machine's speed drifts; benchmarks/check_against.py does the same for
the whole `robolang check`, where the language is a fifth of the time.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

WORKER = r"""
import gc, sys, time
saved = list(sys.path)
sys.path.insert(0, {benchmarks!r})
from bench_check import generate, generate_structured
sys.path[:] = saved  # (bench_check puts its own tree first: the code timed is PYTHONPATH's)
from lang.compiler import compile_source
from lang.parser import parse
from lang.source import SourceFile
shape = {shape!r}
text = generate_structured(6000) if shape == "structured" else generate(10000)
compile_source("HOME\n", "warm.robot")
gc.freeze()
gc.set_threshold(50_000, 20, 1000)  # runtime.cli.check_cmd.collect_young_only's
for _ in sys.stdin:
    start = time.process_time()
    if shape == "parse":
        parse(SourceFile.from_text("b.robot", text))
    else:
        compile_source(text, "b.robot")
    print(time.process_time() - start, flush=True)
    gc.collect()
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("other", type=Path)
    parser.add_argument("--rounds", type=int, default=12)
    parser.add_argument("--shape", choices=("flat", "structured", "parse"), default="flat")
    args = parser.parse_args()
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from timing import CALIBRATION_LOOP, machine_speed

    trees = {"this tree": ROOT, "other": args.other.resolve()}
    code = WORKER.format(benchmarks=str(ROOT / "benchmarks"), shape=args.shape)
    workers = {name: subprocess.Popen([sys.executable, "-c", code], cwd=tree, text=True,
                                      env=dict(os.environ, PYTHONPATH=str(tree)),
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE)
               for name, tree in trees.items()}

    def ask(name: str) -> float:
        worker = workers[name]
        assert worker.stdin is not None and worker.stdout is not None
        worker.stdin.write("\n")
        worker.stdin.flush()
        return float(worker.stdout.readline())

    print(f"machine speed: sum(range({CALIBRATION_LOOP:,})) in {machine_speed():.3f} s CPU; "
          f"load average {os.getloadavg()[0]:.2f}")
    for name in trees:
        ask(name)  # warm
    times: dict[str, list[float]] = {name: [] for name in trees}
    for k in range(args.rounds):
        for name in (list(trees) if k % 2 == 0 else list(trees)[::-1]):
            times[name].append(ask(name))
    for worker in workers.values():
        assert worker.stdin is not None
        worker.stdin.close()
        worker.wait()
    print(f"machine speed after: {machine_speed():.3f} s CPU; load average "
          f"{os.getloadavg()[0]:.2f}")
    for name, t in times.items():
        print(f"{name} ({trees[name]}): min {min(t) * 1000:.1f} ms, median "
              f"{statistics.median(t) * 1000:.1f} ms CPU")
    ratios = [a / b for a, b in zip(times["this tree"], times["other"])]
    what = "parse of the flat" if args.shape == "parse" else \
        f"language phase (compile_source) of the {args.shape}"
    print(f"{what} program, CPU this tree / other: median "
          f"{statistics.median(ratios):.3f} [{min(ratios):.3f}-{max(ratios):.3f}]")


if __name__ == "__main__":
    main()
