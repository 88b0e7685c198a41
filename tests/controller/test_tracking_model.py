"""`robolang run` and the controller's simulated arm report the same tracking error for the same
script (issue 10: pick_and_place was 4.22 mm vs 3.46 mm). The cause: the controller paired each
setpoint with the arm *after* that setpoint had been applied for a period (one period late, so
the error looked smaller); `run` pairs setpoint k with the arm measured at time k. Both now
sample the same way; what may still differ is only the arm's state when the run begins (see
docs/protocol.md, "The simulated arm and `robolang run`")."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys

import pytest

from runtime.controller.arm import simulator_available
from runtime.controller.client import Client

from ctl_helpers import ROOT, wait_status

needs_sim = pytest.mark.skipif(not simulator_available() or importlib.util.find_spec("mujoco")
                               is None, reason="the MuJoCo simulator is not installed")


@needs_sim
def test_controller_sim_and_run_report_the_same_tracking_error(make_controller):
    path = os.path.join(ROOT, "examples", "pick_and_place.robot")
    out = subprocess.run([sys.executable, "-m", "runtime.cli.main", "run", path, "--format",
                          "json"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    expected = json.loads(out.stdout)["max_tip_error_mm"]
    ctl = make_controller(arm="sim", time_scale=50.0)
    with Client(*ctl.address) as client:
        started = client.request("submit", source=open(path).read(), filename=path, bind=False,
                                 timeout=120)
    row = wait_status(ctl.db_path, started["run_id"], timeout=300)
    assert row["status"] == "completed"
    # the controller held the arm at home for a moment before the run (run: a fresh reset);
    # that moves the figure by micrometres, the old one-period misalignment by 0.76 mm. Both now
    # wait at every FINE stop until the tip is in position (issue 14): the idle hold shifts
    # where a wait ends by a period, which moves the figure by up to 0.05 mm (0, 20, 100, 300
    # idle periods give 3.883, 3.883, 3.929, 3.866 mm), still far below a misalignment
    assert row["max_tip_error_mm"] == pytest.approx(expected, abs=0.1)


def test_the_ideal_arm_samples_at_the_reference(make_controller):
    from ctl_helpers import SHORT

    ctl = make_controller()
    with Client(*ctl.address) as client:
        started = client.request("submit", source=SHORT, bind=False)
    row = wait_status(ctl.db_path, started["run_id"])
    assert row["max_tip_error_mm"] == 0.0 and row["max_joint_error_rad"] == 0.0
