"""`check` and `compile` set the garbage collector for one batch (runtime/cli/check_cmd.py) and
give it back: run inside another process (these tests, a script calling runtime.cli.main), a
collector left never collecting the old generations kept every cycle alive afterwards (sockets
and threads of later tests' controllers among them, until their connections failed)."""

from __future__ import annotations

import gc

import pytest

from runtime.cli.main import main


@pytest.mark.parametrize("command", [["check"], ["compile", "-o", "-"]])
def test_the_collector_is_as_it_was_after_a_command(tmp_path, command, capsys):
    script = tmp_path / "p.robot"
    script.write_text("MOVEJ JOINTS(30, 90, -90, -60, 0)\nHOME\n", encoding="utf-8")
    before = gc.get_threshold(), gc.get_freeze_count()
    assert main([*command, str(script)]) == 0
    capsys.readouterr()
    assert (gc.get_threshold(), gc.get_freeze_count()) == before


def test_the_batch_inside_runs_young_only(monkeypatch):
    from runtime.cli import check_cmd

    with check_cmd.collect_young_only():
        assert gc.get_threshold()[0] == check_cmd.YOUNG_THRESHOLD
        assert gc.get_threshold()[2] == 1000
    assert gc.get_threshold()[0] != check_cmd.YOUNG_THRESHOLD
