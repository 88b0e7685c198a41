"""The type checker passes (the configuration is pyproject.toml's [tool.mypy]): default checks
on kinematics, lang and runtime, strict ones on the motion layer (runtime/motion/)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_mypy_passes():
    pytest.importorskip("mypy", reason="mypy is in the [test] extra")
    done = subprocess.run([sys.executable, "-m", "mypy", "--no-incremental"], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr


def test_the_motion_layer_is_checked_strictly(tmp_path):
    """The strict settings reach runtime/motion/: an unannotated function there is an error."""
    pytest.importorskip("mypy")
    probe = ROOT / "runtime" / "motion" / "_strict_probe.py"
    probe.write_text("def f(x):\n    return x\n", encoding="utf-8")
    try:
        done = subprocess.run([sys.executable, "-m", "mypy", "--no-incremental", str(probe)],
                              cwd=ROOT, capture_output=True, text=True, timeout=600)
    finally:
        probe.unlink()
    assert done.returncode == 1 and "no-untyped-def" in done.stdout, done.stdout
