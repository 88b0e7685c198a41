"""Instructions executed by one `robolang check` of a generated program, per tree, counted by
valgrind's callgrind: a figure that does not drift with the shared machine's speed (the same
tree, input and environment give the same count to about 0.01 %, whatever else runs).

Run: python benchmarks/count_instructions.py [OTHER_TREE ...] [--lines 10000] [--structured]
Each tree (this one first) checks the same file (benchmarks/bench_check.generate) in a fresh
process under `valgrind --tool=callgrind`, in-process as the CLI's check does (its collector
setting; imports included, its modules byte-compiled first), with PYTHONHASHSEED=0 and one
OpenBLAS thread. Prints each tree's count and its ratio to this tree's. About 100 s a tree for
10,000 lines. Callgrind counts user-space instructions only: the kernel's page faults (see
runtime/cli/process.py) and waiting are not in it, so it complements CPU and wall times.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from bench_check import generate, generate_structured  # noqa: E402

CHILD = r"""
import contextlib, sys
from kinematics import default_robot
from runtime.motion.check import check_source
try:
    from runtime.cli.check_cmd import collect_young_only
except ImportError:
    collect_young_only = contextlib.nullcontext
path = sys.argv[1]
text = open(path, encoding="utf-8").read()
with collect_young_only():
    check_source(text, path, default_robot())
"""


def count(tree: Path, program: Path) -> int:
    """Instructions of one check of `program` by `tree`'s code."""
    env = dict(os.environ, PYTHONPATH=str(tree), PYTHONHASHSEED="0", OPENBLAS_NUM_THREADS="1")
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env.pop("PYTHONPYCACHEPREFIX", None)
    subprocess.run([sys.executable, "-m", "compileall", "-q", "kinematics", "lang", "runtime"], cwd=tree,
                   env=env, check=True, stdout=subprocess.DEVNULL)
    with tempfile.TemporaryDirectory() as tmp:
        done = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={tmp}/out",
                               sys.executable, "-c", CHILD, str(program)],
                              cwd=tree, env=env, capture_output=True, text=True)
    found = re.search(r"Collected : (\d+)", done.stderr)
    if done.returncode != 0 or found is None:
        raise SystemExit(f"valgrind failed for {tree}:\n{done.stderr[-2000:]}")
    return int(found.group(1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("others", type=Path, nargs="*", help="other checkouts to count")
    parser.add_argument("--lines", type=int, default=10_000)
    parser.add_argument("--structured", action="store_true", help="bench_check.generate_structured")
    args = parser.parse_args()
    if shutil.which("valgrind") is None:
        raise SystemExit("valgrind is not installed (Debian: apt-get install valgrind)")
    trees = [ROOT, *(t.resolve() for t in args.others)]
    maker = generate_structured if args.structured else generate
    with tempfile.TemporaryDirectory() as tmp:
        program = Path(tmp) / "generated.robot"
        program.write_text(maker(args.lines), encoding="utf-8")
        print(f"robolang check of {maker.__name__}({args.lines:,}), instructions (callgrind):")
        first = None
        for tree in trees:
            n = count(tree, program)
            first = first or n
            print(f"  {str(tree):40s} {n:>16,}  {n / first:6.3f}x this tree's")


if __name__ == "__main__":
    main()
