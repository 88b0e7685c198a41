"""Packaging as a new user met it (issue 10): the README's first screen works on an externally
managed Python, tested majors are bounded, the license is an SPDX string, every package is
listed, `robolang --version` exists, and an empty NO_COLOR does not turn colour off."""

from __future__ import annotations

import os
import pty
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_readme_first_screen_makes_a_venv_before_installing():
    lines = (ROOT / "README.md").read_text().splitlines()[:40]
    venv = lines.index("python3 -m venv .venv && . .venv/bin/activate")
    install = lines.index("pip install . && robolang run examples/pick_and_place.robot")
    tests = lines.index("pip install -e '.[test]' && python -m pytest")
    assert venv < install < tests


@pytest.mark.parametrize("name", ["numpy", "scipy", "mujoco", "lark", "matplotlib"])
def test_tested_major_versions_are_bounded(name):
    spec = next(d for d in PYPROJECT["project"]["dependencies"] if re.match(rf"{name}\b", d))
    upper = re.search(r"<\s*(\d+)", spec)
    assert upper, f"{spec} has no upper bound"
    from importlib.metadata import version

    installed = int(version(name).split(".")[0])  # the version this suite runs on
    assert installed < int(upper.group(1)), f"the tested {name} {version(name)} is outside {spec}"


def test_license_is_an_spdx_string():
    assert PYPROJECT["project"]["license"] == "MIT"
    requires = PYPROJECT["build-system"]["requires"]
    assert any(re.fullmatch(r"setuptools>=(\d+)", r) and int(r.split(">=")[1]) >= 77 for r in requires)


def test_every_folder_with_package_files_is_listed():
    """setuptools warns about (and will ignore) an importable folder missing from `packages`."""
    listed = set(PYPROJECT["tool"]["setuptools"]["packages"])
    tops = [p.name for p in ROOT.iterdir() if (p / "__init__.py").is_file()]
    assert {"kinematics", "lang", "robolang", "runtime"} <= set(tops), tops
    for top in tops:
        for folder in [ROOT / top, *[p for p in (ROOT / top).rglob("*") if p.is_dir()]]:
            if folder.name == "__pycache__" or not any(f.is_file() and not f.name.endswith(".pyc")
                                                       for f in folder.iterdir()):
                continue
            assert ".".join(folder.relative_to(ROOT).parts) in listed, folder
    assert PYPROJECT["tool"]["setuptools"]["package-data"]["kinematics.data"] == ["*.toml"]


def test_version_flag_prints_the_package_version():
    from runtime import __version__

    done = subprocess.run([sys.executable, "-m", "runtime.cli.main", "--version"], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and done.stdout.strip() == f"robolang {__version__}"
    assert PYPROJECT["project"]["dynamic"] == ["version"]
    assert PYPROJECT["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "runtime.__version__"}


def _check_on_a_terminal(tmp_path, no_color: str | None) -> bytes:
    """`robolang check` of a script with a warning, its stdout a terminal."""
    script = tmp_path / "w.robot"
    script.write_text("POS unused = XYZPR(300, 0, 200, -90, 0)\nMOVEJ 0, 90, -90, -90, 0\n")
    env = {k: v for k, v in os.environ.items() if k != "NO_COLOR"}
    if no_color is not None:
        env["NO_COLOR"] = no_color
    leader, follower = pty.openpty()
    process = subprocess.Popen([sys.executable, "-m", "runtime.cli.main", "check", str(script)], cwd=ROOT,
                               env=env, stdout=follower, stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL)
    os.close(follower)
    output = b""
    while True:
        try:
            chunk = os.read(leader, 4096)
        except OSError:  # EIO once the child closed its end
            break
        if not chunk:
            break
        output += chunk
    os.close(leader)
    assert process.wait(timeout=60) == 0
    assert b"W010" in output
    return output


@pytest.mark.parametrize("value,coloured", [(None, True), ("", True), ("1", False), ("0", False)])
def test_only_a_non_empty_no_color_turns_colour_off(tmp_path, value, coloured):
    assert (b"\x1b[" in _check_on_a_terminal(tmp_path, value)) == coloured
