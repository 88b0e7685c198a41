"""Fixtures for the controller tests: in-process controllers on loopback.

Every controller runs on 127.0.0.1 port 0 with the ideal arm at 20 × real time unless a test
asks otherwise, and is closed (threads joined, log flushed) when the test ends.
"""

from __future__ import annotations

import pytest

from kinematics import load_robot
from runtime.controller.app import Controller, Options


@pytest.fixture(scope="session")
def robot():
    return load_robot(None)


@pytest.fixture
def make_controller(robot, tmp_path):
    started = []

    def make(**overrides):
        fields = dict(db=str(tmp_path / f"log{len(started)}.db"), time_scale=20.0, arm="ideal",
                      heartbeat=0.3, inline_check=True)
        fields.update(overrides)
        controller = Controller(robot, Options(**fields)).start()
        started.append(controller)
        return controller

    yield make
    for controller in started:
        controller.close()
