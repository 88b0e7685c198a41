"""Who holds the run, on the wire: `status.run.bound_by` names the bound connection as
`status.clients` names clients, `run_started` / `run_resumed` carry it, `release` logs
`run_released`; telemetry carries the controller's wall clock (`wall`) of its tick."""

from __future__ import annotations

import time

from runtime.controller.client import Client

from ctl_helpers import SHORT


def _events_until(client, kind: str, timeout: float = 10.0) -> list[dict]:
    out, deadline = [], time.monotonic() + timeout
    while time.monotonic() < deadline:
        event = client.next_event(timeout=1.0)
        if event is None:
            continue
        out.append(event)
        if event["event"] == kind:
            return out
    raise AssertionError(f"no {kind} within {timeout} s: {[e['event'] for e in out]}")


def test_status_names_the_client_bound_to_the_run_and_release_is_logged(make_controller):
    ctl = make_controller(time_scale=2.0)  # 12.8 s of program: 6.4 s of wall time
    operator, watcher = Client(*ctl.address, name="hmi one"), Client(*ctl.address, name="watch")
    try:
        watcher.request("subscribe", telemetry=False)
        started = operator.request("submit", source=SHORT)
        hello = operator.request("hello", client="hmi one")
        run = watcher.request("status")["run"]
        assert run["bound"] is True
        assert run["bound_by"] == {"conn": hello["conn"], "client": "hmi one",
                                   "peer": next(c["peer"] for c in watcher.request("status")[
                                       "clients"] if c["conn"] == hello["conn"])}
        first = _events_until(watcher, "run_started")[-1]
        assert first["bound_by"] == hello["conn"] and first["bound"] is True
        assert operator.request("release")["released"] == started["run_id"]
        released = _events_until(watcher, "run_released")[-1]
        assert released["conn"] == hello["conn"] and released["run"] == started["run_id"]
        run = watcher.request("status")["run"]
        assert run["bound"] is False and run["bound_by"] is None
        assert watcher.request("release")["released"] is None  # not bound to it: nothing logged
        watcher.request("pause")
        resumed_reply = watcher.request("resume")
        assert resumed_reply["state"] == "running"
        resumed = _events_until(watcher, "run_resumed")[-1]
        watcher_conn = watcher.request("hello", client="watch")["conn"]
        assert resumed["bound_by"] == watcher_conn  # an unbound run binds to who resumes it
        assert watcher.request("status")["run"]["bound_by"]["client"] == "watch"
        kinds = [e["event"] for e in _events_until(watcher, "run_completed", timeout=20)]
        assert "run_released" not in kinds  # only the one release that released something
    finally:
        operator.close()
        watcher.close()


def test_status_of_an_unbound_run_has_no_holder(make_controller):
    ctl = make_controller(time_scale=2.0)
    client = Client(*ctl.address)
    try:
        client.request("submit", source=SHORT, bind=False)
        run = client.request("status")["run"]
        assert run["bound"] is False and run["bound_by"] is None
        client.request("stop")
    finally:
        client.close()


def test_telemetry_carries_the_controllers_wall_clock_of_the_tick(make_controller):
    ctl = make_controller(time_scale=20.0)
    client = Client(*ctl.address)
    try:
        client.request("subscribe")
        client.request("submit", source=SHORT)
        samples = []
        while len(samples) < 200:
            event = client.next_event(timeout=5.0)
            assert event is not None
            if event["event"] == "telemetry" and event["run"] is not None:
                samples.append((event["wall"], event["t"], time.time()))
        walls = [w for w, _, _ in samples]
        assert walls == sorted(walls)
        assert all(w <= arrived + 1e-3 for w, _, arrived in samples)  # stamped before it left
        # at 20 x the wall clock advances 1/20 of the arm's clock, tick for tick
        span_wall, span_t = walls[-1] - walls[0], samples[-1][1] - samples[0][1]
        assert abs(span_wall - span_t / 20.0) < 0.5 * span_t / 20.0
        client.request("stop")
    finally:
        client.close()
