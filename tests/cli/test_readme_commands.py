"""The README as a new user reads it (audit after the merges): its Commands block names every
subcommand and every option each one really takes, every subcommand option has help text, and
the `check` output it quotes is what the named command prints today."""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from runtime.cli.main import build_parser

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text()


def _commands_block() -> str:
    start = README.index("## Commands")
    return README[start:README.index("```\n", README.index("```\n", start) + 4)]


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


SUBCOMMANDS = sorted(_subparsers())


@pytest.mark.parametrize("name", SUBCOMMANDS)
def test_readme_commands_block_lists_every_subcommand_and_its_options(name):
    block = _commands_block()
    assert re.search(rf"(^|\|\s|\s\s){re.escape(name)}(\s|$)", block, re.M), name
    sub = _subparsers()[name]
    for action in sub._actions:
        longs = [o for o in action.option_strings if o.startswith("--") and o != "--help"]
        for option in longs:
            assert option in block, f"{name} {option} missing from the README's Commands block"


@pytest.mark.parametrize("name", SUBCOMMANDS)
def test_every_subcommand_argument_has_help(name):
    for action in _subparsers()[name]._actions:
        assert action.help, f"robolang {name}: {action.option_strings or action.dest} has no help"


def test_readme_check_example_is_what_the_named_command_prints():
    match = re.search(r"What `robolang check (\S+)` prints[^`]*```\n(.*?)```", README, re.S)
    assert match, "the README's check example must name the command that prints it"
    env = {**os.environ, "NO_COLOR": "1"}
    done = subprocess.run([sys.executable, "-m", "runtime.cli.main", "check", match.group(1)],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 1
    assert done.stdout == match.group(2)
