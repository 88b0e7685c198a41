"""runtime/cli/process.py: the batch commands tune robolang's own process only (the console
script, `python -m robolang`), never a process that calls main(argv) (these tests)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from runtime.cli import process
from runtime.cli.main import main

PROBE = """import json, sys
from runtime.cli.process import tune_for
applied = tune_for(sys.argv[1])
import os
print(json.dumps([applied.allocator, applied.blas_threads, os.environ.get("OPENBLAS_NUM_THREADS")]))
"""


def _probe(command: str, env: dict[str, str]) -> list:
    import json

    out = subprocess.run([sys.executable, "-c", PROBE, command], env=env, capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout)


def _env_without_blas() -> dict[str, str]:
    env = dict(os.environ)
    env.pop("OPENBLAS_NUM_THREADS", None)
    return env


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's malloc")
def test_a_batch_command_in_a_fresh_process_sets_the_allocator_and_one_blas_thread():
    assert _probe("check", _env_without_blas()) == [True, True, "1"]
    assert _probe("dryrun", _env_without_blas()) == [True, True, "1"]


def test_the_users_blas_threads_are_kept():
    env = dict(_env_without_blas(), OPENBLAS_NUM_THREADS="2")
    assert _probe("check", env)[1:] == [False, "2"]


def test_the_long_lived_commands_are_not_tuned():
    for command in ("controller", "panel", "lsp"):
        assert _probe(command, _env_without_blas()) == [False, False, None]


def test_after_numpy_is_imported_blas_is_left_alone(monkeypatch):
    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    import numpy  # noqa: F401  (as in this test process)

    monkeypatch.setattr(process, "_keep_freed_memory", lambda: False)
    assert process.tune_for("check") == process.ProcessSettings(False, False)
    assert "OPENBLAS_NUM_THREADS" not in os.environ


def test_main_with_argv_never_tunes_the_callers_process(tmp_path, monkeypatch, capsys):
    def refuse(command):
        raise AssertionError(f"tuned the caller's process for {command}")

    monkeypatch.setattr(process, "tune_for", refuse)
    script = tmp_path / "p.robot"
    script.write_text("MOVEJ JOINTS(30, 90, -90, -60, 0)\nHOME\n", encoding="utf-8")
    assert main(["check", str(script)]) == 0
    capsys.readouterr()


def test_the_console_entry_tunes_before_the_command_runs(tmp_path, monkeypatch, capsys):
    seen = []
    monkeypatch.setattr(process, "tune_for", lambda command: seen.append(command))
    script = tmp_path / "p.robot"
    script.write_text("HOME\n", encoding="utf-8")
    monkeypatch.setattr(sys, "argv", ["robolang", "check", str(script)])
    assert main() == 0
    capsys.readouterr()
    assert seen == ["check"]
