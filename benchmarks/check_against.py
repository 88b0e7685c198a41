"""`robolang check` of a generated program by this tree and another one, alternately: the ratio
holds while the shared machine's speed drifts (the absolute figures do not).

Run: python benchmarks/check_against.py OTHER_TREE [--lines 10000] [--rounds 5] [--command check]
OTHER_TREE: a checkout of another commit (e.g. `git worktree add /tmp/before <commit>`). Each
round runs both trees' CLI on the same file (benchmarks/bench_check.generate), in a fresh
process each, this tree first in odd rounds; prints each run's CPU and wall time, its minor
page faults (fresh pages from the kernel; see runtime/cli/process.py), and the
medians, with the machine's speed before and after (benchmarks/timing.machine_speed).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from bench_check import generate  # noqa: E402
from timing import CALIBRATION_LOOP, machine_speed  # noqa: E402


def run(tree: Path, command: str, path: str, bytecode: Path) -> tuple[float, float, int, int]:
    """(CPU s, wall s, exit code, minor page faults) of one `robolang <command> path` by the
    tree's own code, with its modules byte-compiled into `bytecode` (as an installed robolang
    runs: a tree without bytecode compiles every module each run, some 0.1-0.2 s, whatever
    PYTHONDONTWRITEBYTECODE the caller's shell sets)."""
    env = dict(os.environ, PYTHONPATH=str(tree), PYTHONPYCACHEPREFIX=str(bytecode))
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "runtime.cli.main", command, path], cwd=tree, env=env,
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, wall, done.returncode, after.ru_minflt - before.ru_minflt


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("other", type=Path)
    parser.add_argument("--lines", type=int, default=10_000)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--command", default="check", choices=("check", "dryrun"))
    args = parser.parse_args()
    trees = {"this tree": ROOT, "other": args.other.resolve()}
    print(f"machine speed: sum(range({CALIBRATION_LOOP:,})) in {machine_speed():.3f} s CPU; "
          f"load average {os.getloadavg()[0]:.2f}")
    with tempfile.TemporaryDirectory() as tmp:
        path = str(Path(tmp) / "generated.robot")
        Path(path).write_text(generate(args.lines), encoding="utf-8")
        bytecode = {name: Path(tmp) / f"bytecode-{k}" for k, name in enumerate(trees)}
        for name, tree in trees.items():  # warm: bytecode, the parser's table cache
            run(tree, args.command, path, bytecode[name])
        times: dict[str, list[tuple[float, float]]] = {name: [] for name in trees}
        for k in range(args.rounds):
            order = list(trees) if k % 2 == 0 else list(trees)[::-1]
            for name in order:
                cpu, wall, code, faults = run(trees[name], args.command, path, bytecode[name])
                times[name].append((cpu, wall))
                print(f"  round {k + 1} {name:9s}: CPU {cpu:6.2f} s, wall {wall:6.2f} s, "
                      f"{faults:,} page faults, exit {code}")
    print(f"machine speed after: {machine_speed():.3f} s CPU; load average {os.getloadavg()[0]:.2f}")
    medians = {name: statistics.median(c for c, _ in t) for name, t in times.items()}
    for name, t in times.items():
        print(f"{name} ({trees[name]}): median CPU {medians[name]:.2f} s, "
              f"median wall {statistics.median(w for _, w in t):.2f} s")
    ratios = [a[0] / b[0] for a, b in zip(times["this tree"], times["other"])]
    print(f"robolang {args.command} of {args.lines:,} generated lines, CPU this tree / other: median "
          f"{statistics.median(ratios):.2f} [{min(ratios):.2f}-{max(ratios):.2f}]")


if __name__ == "__main__":
    main()
