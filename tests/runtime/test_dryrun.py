"""`robolang dryrun`: summaries and setpoint files against goldens, formats, determinism, errors.

Goldens in tests/runtime/golden/: `NAME.summary` (the printed table) and `NAME.csv` (every 25th
setpoint of the CSV export, compared as numbers to 1e-9). Regenerate after an intended change
with ROBOLANG_UPDATE_GOLDENS=1 and review the diff.
"""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path

import numpy as np
import pytest

from runtime.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = sorted((ROOT / "examples").glob("*.robot"))
GOLDEN = Path(__file__).parent / "golden"
UPDATE = os.environ.get("ROBOLANG_UPDATE_GOLDENS") == "1"
DECIMATE = 25


def dryrun(capsys, *argv) -> tuple[int, str, str]:
    code = main(["dryrun", *argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def compare_text(actual: str, golden: Path) -> None:
    if UPDATE:
        golden.parent.mkdir(exist_ok=True)
        golden.write_text(actual, encoding="utf-8")
    assert golden.exists(), f"missing golden {golden.name}; run with ROBOLANG_UPDATE_GOLDENS=1"
    assert actual == golden.read_text(encoding="utf-8")


def rows(text: str) -> list[list[str]]:
    return list(csv.reader(io.StringIO(text)))


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_summary_golden(path, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    code, out, err = dryrun(capsys, f"examples/{path.name}")
    assert code == 0, err
    compare_text(out, GOLDEN / f"{path.stem}.summary")


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_setpoint_golden(path, capsys, monkeypatch, tmp_path):
    monkeypatch.chdir(ROOT)
    out = tmp_path / "setpoints.csv"
    code, _, err = dryrun(capsys, f"examples/{path.name}", "-o", str(out))
    assert code == 0, err
    table = rows(out.read_text())
    sampled = [table[0]] + table[1::DECIMATE] + [table[-1]]
    text = "".join(",".join(r) + "\n" for r in sampled)
    golden = GOLDEN / f"{path.stem}.csv"
    if UPDATE:
        golden.write_text(text, encoding="utf-8")
    expected = rows(golden.read_text(encoding="utf-8"))
    assert sampled[0] == expected[0]  # the documented columns
    assert len(sampled) == len(expected)
    for got, want in zip(sampled[1:], expected[1:]):
        assert got[1:4] == want[1:4]  # file, line, instruction
        assert np.allclose([float(v) for v in got[4:] + got[:1]],
                           [float(v) for v in want[4:] + want[:1]], rtol=0, atol=1e-9)


def test_csv_columns_are_documented(capsys, tmp_path):
    out = tmp_path / "p.csv"
    assert dryrun(capsys, str(EXAMPLES[0]), "-o", str(out))[0] == 0
    header = out.read_text().splitlines()[0].split(",")
    assert header[:4] == ["time_s", "file", "line", "instruction"]
    assert header[4:9] == [f"{n}_rad" for n in ("base", "shoulder", "elbow", "wrist_pitch", "wrist_roll")]
    assert header[-1] == "gripper_m" and len(header) == 20
    docs = (ROOT / "docs" / "dryrun.md").read_text()
    for column in ("time_s", "base_rad", "base_rad_s", "base_rad_s2", "gripper_m"):
        assert column in docs


def test_json_is_a_ros_joint_trajectory(capsys, tmp_path):
    out = tmp_path / "p.json"
    assert dryrun(capsys, str(EXAMPLES[0]), "-o", str(out))[0] == 0
    document = json.loads(out.read_text())
    assert document["joint_names"] == ["base", "shoulder", "elbow", "wrist_pitch", "wrist_roll"]
    points = document["points"]
    assert {"positions", "velocities", "accelerations", "time_from_start"} <= set(points[0])
    times = [p["time_from_start"]["sec"] + p["time_from_start"]["nanosec"] * 1e-9 for p in points]
    assert np.allclose(np.diff(times), 0.01)
    assert len(document["robolang"]["line"]) == len(points)


def test_npz_holds_the_same_setpoints_as_csv(capsys, tmp_path):
    assert dryrun(capsys, str(EXAMPLES[0]), "-o", str(tmp_path / "p.npz"))[0] == 0
    assert dryrun(capsys, str(EXAMPLES[0]), "-o", str(tmp_path / "p.csv"))[0] == 0
    data = np.load(tmp_path / "p.npz")
    table = np.array([[float(v) for v in r[4:9]] for r in rows((tmp_path / "p.csv").read_text())[1:]])
    assert data["q"].shape == table.shape
    assert np.allclose(data["q"], table, atol=1e-11)
    assert list(data["joint_names"]) == ["base", "shoulder", "elbow", "wrist_pitch", "wrist_roll"]


@pytest.mark.parametrize("suffix", ["csv", "json", "npz"])
def test_output_is_deterministic(suffix, capsys, tmp_path):
    a, b = tmp_path / f"a.{suffix}", tmp_path / f"b.{suffix}"
    assert dryrun(capsys, str(EXAMPLES[1]), "-o", str(a))[0] == 0
    assert dryrun(capsys, str(EXAMPLES[1]), "-o", str(b))[0] == 0
    assert a.read_bytes() == b.read_bytes()


def test_script_with_errors_writes_nothing_and_keeps_an_existing_file(capsys, tmp_path):
    script = tmp_path / "bad.robot"
    script.write_text("MOVEJ XYZPR(900, 0, 300, -90, 0)\n")
    out = tmp_path / "keep.csv"
    out.write_text("previous results\n")
    code, _, err = dryrun(capsys, str(script), "-o", str(out))
    assert code == 1 and "E020" in err
    assert out.read_text() == "previous results\n"
    assert {p.name for p in tmp_path.iterdir()} == {"bad.robot", "keep.csv"}  # no temporary left


def test_unknown_output_format_is_a_usage_error(capsys, tmp_path):
    code, _, err = dryrun(capsys, str(EXAMPLES[0]), "-o", str(tmp_path / "p.xlsx"))
    assert code == 2 and "format" in err


def test_unwritable_output_is_reported(capsys, tmp_path):
    code, _, err = dryrun(capsys, str(EXAMPLES[0]), "-o", str(tmp_path / "missing" / "p.csv"))
    assert code == 2 and "cannot write" in err


def test_json_summary(capsys):
    code, out, _ = dryrun(capsys, str(EXAMPLES[0]), "--format", "json")
    assert code == 0
    document = json.loads(out)
    assert document["cycle_time_s"] > 0
    assert sum(r["duration_s"] for r in document["rows"]) == pytest.approx(document["cycle_time_s"])
