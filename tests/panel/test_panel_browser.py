"""The panel in a real browser: headless Debian Chromium driven by Playwright.

Every test runs real `robolang controller --arm ideal` and `robolang panel` processes and
drives the page as an operator would (typing, clicking). Screenshots go to tests/panel/shots/.
"""

from __future__ import annotations

import json
import os
import sqlite3
import time

import pytest

from panel_harness import ROOT

EXAMPLE = os.path.join(ROOT, "examples", "pick_and_place.robot")
# 12.82 s planned: a joint move, a straight line, a delay and home
SHORT = ("SPEED 50\nMOVEJ JOINTS(30, 90, -90, -60, 0)\n"
         "MOVES XYZPR(300, 0, 200, -90, 0) SPEED 100 mm/s\nDELAY 1 s\nHOME\n")
BAD = ("SPEED 50\n"
       "MOVEJ JOINTS(30, 90, -90, -60, 0)\n"
       "SPEED 500\n"  # E050 at line 3
       "MOVES XYZPR(300, 0, 200, -90, 0) SPEED 100 mm/s\n"
       "\n"
       "DELAY -1 s\n")  # E051 at line 6


def text(page, selector: str) -> str:
    return page.eval_on_selector(selector, "el => el.textContent")


def open_panel(browser, panel):
    page = browser.new_page(viewport={"width": 1500, "height": 1300})
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.goto(panel.url)
    page.wait_for_function("document.getElementById('link').classList.contains('up')",
                           timeout=20000)
    return page, errors


def wait_text(page, selector: str, predicate: str, timeout: float = 30000) -> None:
    page.wait_for_function(
        f"(() => {{ const t = document.querySelector({json.dumps(selector)}).textContent; "
        f"return {predicate}; }})()", timeout=timeout)


def send_script(page, source: str) -> None:
    page.fill("#script", source)
    page.click("#btn-send")


def run_row(db: str, run_id: int) -> dict:
    with sqlite3.connect(db) as conn:
        conn.row_factory = sqlite3.Row
        return dict(conn.execute("SELECT * FROM runs WHERE id=?", (run_id,)).fetchone())


def wait_run(db: str, run_id: int, statuses=("completed",), timeout: float = 60.0) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            row = run_row(db, run_id)
        except (sqlite3.Error, TypeError):
            row = None
        if row and row["status"] in statuses:
            return row
        time.sleep(0.1)
    raise AssertionError(f"run {run_id} not {statuses} within {timeout} s: {row}")


def started_run(page, cmd: str = "submit") -> int:
    wait_text(page, "#notice", f"t.startsWith('{cmd}: ok (run ')")
    notice = text(page, "#notice")
    return int(notice.split("(run ")[1].split(")")[0])


def last_sample(db: str, run_id: int) -> dict:
    with sqlite3.connect(db) as conn:
        body = conn.execute("SELECT body FROM telemetry WHERE run_id=? ORDER BY seq DESC LIMIT 1",
                            (run_id,)).fetchone()[0]
    return json.loads(body)


def test_page_loads_with_plotly_from_the_panel_and_nothing_from_the_network(
        browser, controllers, panels, shots):
    controller = controllers(time_scale=8)
    panel = panels(controller.address)
    page = browser.new_page()
    hosts = []
    page.on("request", lambda request: hosts.append(request.url.split("/")[2]))
    page.goto(panel.url)
    page.wait_for_function("document.getElementById('link').classList.contains('up')")
    assert page.evaluate("typeof Plotly") == "object"
    assert set(hosts) == {panel.url.split("/")[2]}, hosts
    assert "arm ideal" in text(page, "#controller-info")
    assert text(page, "#policy") == "continue"
    page.wait_for_function("window.panelStats.draws > 0")
    assert page.evaluate("document.querySelectorAll('#view3d .main-svg').length") > 0
    shots(page, "loaded")


def test_io_strip_shows_the_inputs_a_client_sets(browser, controllers, panels, shots):
    from runtime.controller.client import Client

    controller = controllers(time_scale=8)
    panel = panels(controller.address)
    page, errors = open_panel(browser, panel)
    assert page.evaluate("document.querySelectorAll('#io-in .lamp').length") == 16
    assert page.evaluate("document.querySelectorAll('#io-out .lamp.on').length") == 0
    with Client("127.0.0.1", controller.port) as client:
        client.request("set_input", channel=3, on=True)
        client.request("set_input", channel=16, on=True)
    page.wait_for_function("document.querySelectorAll('#io-in .lamp.on').length === 2",
                           timeout=20000)
    lit = page.eval_on_selector_all("#io-in .lamp.on", "els => els.map(e => e.textContent)")
    assert lit == ["3", "16"] and text(page, "#io-wait") == "no WAIT"
    shots(page, "io_strip")
    assert not errors, errors


def test_program_sent_from_page_runs_to_end_with_numbers_and_line_updating(
        browser, controllers, panels, shots):
    controller = controllers(time_scale=2)  # 12 s: time to see the numbers change, even under load
    panel = panels(controller.address)
    page, errors = open_panel(browser, panel)
    with open(EXAMPLE, encoding="utf-8") as handle:
        source = handle.read()
    send_script(page, source)
    run_id = started_run(page)
    xs, seqs = set(), set()
    deadline = time.monotonic() + 60
    while "completed" not in text(page, "#run-title") and time.monotonic() < deadline:
        xs.add(text(page, "#x"))
        seqs.add(text(page, "#seq"))
        if len(seqs) == 5:
            shots(page, "running")
        time.sleep(0.1)
    assert "completed" in text(page, "#run-title")
    motion_lines = [i + 1 for i, line in enumerate(source.splitlines())
                    if line.split()[:1] and line.split()[0] in ("MOVEJ", "MOVES", "HOME")]
    assert motion_lines[0] == 9  # HOME at the start: no time, the arm starts there
    motion_lines = motion_lines[1:]
    lines = page.evaluate("window.panelStats.lines")  # every line the page marked as run
    assert lines == sorted(lines) and set(motion_lines) <= set(lines), (lines, motion_lines)
    done = page.eval_on_selector_all(".src-line.done", "els => els.map(e => Number(e.dataset.line))")
    assert set(motion_lines) <= set(done)
    assert len(xs) >= 4 and len(seqs) >= 8, (xs, seqs)
    row = wait_run(controller.db, run_id)
    assert row["status"] == "completed"
    assert row["client"] == "robolang panel " + panel.url.split("/")[2]  # names its own address
    # the numbers are the controller's, not thinned: the last sample, to the digit shown
    wait_text(page, "#progress", "t.startsWith('100 %')")
    final = last_sample(controller.db, run_id)
    for axis, value in zip("xyz", final["tip_mm"]):
        assert text(page, f"#{axis}") == f"{value:.2f}"
    assert page.evaluate("document.getElementById('fig-joints').data[0].x.length") > 50
    assert page.evaluate("document.getElementById('view3d').data.length") == 4  # path, travelled, arm, gripper
    shots(page, "completed")
    assert errors == []


def test_pause_resume_stop_home_from_the_buttons(browser, controllers, panels, shots):
    controller = controllers(time_scale=2)
    panel = panels(controller.address)
    page, _ = open_panel(browser, panel)
    with open(EXAMPLE, encoding="utf-8") as handle:
        send_script(page, handle.read())
    run_id = started_run(page)
    wait_text(page, "#state", "t === 'running'")
    page.click("#btn-pause")
    wait_text(page, "#state", "t === 'paused'")
    wait_text(page, "#run-title", "t.endsWith('· paused')")  # at rest
    tau = text(page, "#cycle")
    time.sleep(0.5)
    assert text(page, "#cycle") == tau  # held: program time stands still
    shots(page, "paused")
    page.click("#btn-resume")
    wait_text(page, "#state", "t === 'running'")
    page.click("#btn-stop")
    assert page.is_visible("#confirm")  # a confirmation first, nothing sent yet
    page.click("#confirm-no")
    assert not page.is_visible("#confirm")
    time.sleep(0.3)
    assert text(page, "#state") == "running"
    page.click("#btn-stop")
    shots(page, "confirm-stop")
    page.click("#confirm-yes")
    wait_text(page, "#state", "t === 'stopped'")
    assert wait_run(controller.db, run_id, ("stopped",))["status"] == "stopped"
    page.wait_for_selector("#home-required:not([hidden])", timeout=10000)  # stopped mid-path
    assert "rests away from home (stopped)" in text(page, "#home-why")
    page.wait_for_function("!document.getElementById('btn-home').disabled")
    page.click("#btn-home")
    home_id = started_run(page, "home")
    assert home_id == run_id + 1
    row = wait_run(controller.db, home_id)
    assert row["kind"] == "home"
    wait_text(page, "#run-title", "t.includes('home') && t.includes('completed')")
    page.wait_for_selector("#home-required", state="hidden", timeout=10000)
    assert text(page, "#btn-send") == "Send"
    shots(page, "homed")


@pytest.mark.parametrize("how", ["tab_closed", "panel_stopped"])
def test_program_finishes_when_the_tab_closes_or_the_panel_stops(
        browser, controllers, panels, how):
    # link loss `stop` on the controller: had the panel's own link carried the run away with
    # it, the program would end `stopped`; the paper's claim is that it finishes
    controller = controllers(time_scale=4, link_loss="stop")
    panel = panels(controller.address)
    page, _ = open_panel(browser, panel)
    send_script(page, SHORT)
    run_id = started_run(page)
    wait_text(page, "#state", "t === 'running'")
    assert "this panel" in text(page, "#holder")  # the panel holds the run
    if how == "tab_closed":
        page.close()
    else:
        assert panel.stop() == 0
    row = wait_run(controller.db, run_id, ("completed", "stopped", "faulted"))
    assert row["status"] == "completed", row


def test_controller_restarted_the_page_shows_it_and_recovers(browser, controllers, panels, shots):
    controller = controllers(time_scale=8)
    panel = panels(controller.address)
    page, _ = open_panel(browser, panel)
    seq_before = int(text(page, "#seq") or 0) if text(page, "#seq") != "–" else 0
    controller.kill()
    page.wait_for_selector("#banner:not([hidden])", timeout=20000)
    assert "unreachable" in text(page, "#banner").lower()
    assert "UNREACHABLE" in text(page, "#link")
    shots(page, "unreachable")
    page.click("#btn-home")  # a command while down: refused with a clear reason
    wait_text(page, "#notice", "t.includes('unreachable')")
    assert page.is_hidden("#home-required")  # a clean controller had the arm at home
    controller.start()
    page.wait_for_selector("#banner", state="hidden", timeout=20000)
    # a killed controller does not know where the arm is (status.homed false): the page says
    # so before anything is sent, and the Send button asks for home first
    page.wait_for_selector("#home-required:not([hidden])", timeout=10000)
    assert "did not stop cleanly" in text(page, "#home-why")
    assert "tick “home first”" in text(page, "#home-why")
    assert text(page, "#btn-send") == "Send (tick home first)"
    assert page.eval_on_selector("#home-first-label", "e => e.classList.contains('needed')")
    shots(page, "home-required")
    send_script(page, SHORT)  # sent anyway: refused, and the refusal says what to click
    wait_text(page, "#notice", "t.startsWith('submit refused')")
    assert "not known" in text(page, "#notice") and "tick “home first”" in text(page, "#notice")
    assert "ok (run" not in text(page, "#notice")
    page.check("#home-first")
    assert text(page, "#btn-send") == "Home first, then send"
    assert not page.eval_on_selector("#home-first-label", "e => e.classList.contains('needed')")
    send_script(page, SHORT)
    run_id = started_run(page)
    wait_text(page, "#run-title", "t.includes('completed')")
    assert wait_run(controller.db, run_id)["status"] == "completed"
    page.wait_for_selector("#home-required", state="hidden", timeout=10000)  # homed now
    page.uncheck("#home-first")
    assert text(page, "#btn-send") == "Send"
    assert int(text(page, "#seq")) > seq_before + 205000  # numbering went on past the crash
    events = text(page, "#events")
    assert "controller_started" in events  # caught up from the log, events included
    shots(page, "recovered")


def test_script_with_errors_shows_diagnostics_at_their_lines(browser, controllers, panels, shots):
    from kinematics import load_robot
    from runtime.controller.checker import check

    controller = controllers(time_scale=8)
    panel = panels(controller.address)
    page, _ = open_panel(browser, panel)
    expected = {d["span"]["line"] for d in check(BAD, "bad.robot", load_robot(None)).diagnostics}
    assert expected == {3, 6}
    page.fill("#filename", "bad.robot")
    page.fill("#script", BAD)
    page.click("#btn-check")
    page.wait_for_selector("#gutter div.error")
    marked = set(page.eval_on_selector_all("#gutter div.error, #gutter div.warning",
                                           "els => els.map(e => Number(e.dataset.line))"))
    assert marked == expected
    items = page.eval_on_selector_all("#diagnostics li", "els => els.map(e => e.textContent)")
    assert [item.split()[:3] for item in items] == [["line", "3:7", "E050"], ["line", "6:7", "E051"]]
    assert page.eval_on_selector("#gutter div[data-line='6']", "e => e.textContent") == "E051 6"
    shots(page, "diagnostics")
    page.fill("#script", "")  # sending it: the controller refuses it, same lines
    page.fill("#script", BAD)
    page.click("#btn-send")
    wait_text(page, "#notice", "t.includes('refused')")
    page.wait_for_selector("#gutter div.error")
    again = set(page.eval_on_selector_all("#gutter div.error, #gutter div.warning",
                                          "els => els.map(e => Number(e.dataset.line))"))
    assert again == expected


def test_two_panels_show_who_holds_the_run_and_the_second_cannot_take_it(
        browser, controllers, panels):
    controller = controllers(time_scale=1)  # 12.8 s: still running when the second panel tries
    first, second = panels(controller.address), panels(controller.address)
    page1, _ = open_panel(browser, first)
    page2, _ = open_panel(browser, second)
    send_script(page1, SHORT)
    started_run(page1)
    wait_text(page1, "#holder", "t.startsWith('this panel')")
    conn1 = int(text(page1, "#holder").split("conn ")[1].rstrip(")"))
    # the second page names exactly who holds it: the controller's status.run.bound_by
    name1 = "robolang panel " + first.url.split("/")[2]
    wait_text(page2, "#holder", f"t.startsWith({json.dumps(f'conn {conn1}: {name1} at 127.0.0.1:')})")
    send_script(page2, SHORT)
    wait_text(page2, "#notice", "t.includes('refused')")
    assert f"held by conn {conn1}: {name1}" in text(page2, "#notice")
    assert "running" in text(page1, "#run-title")  # the first panel's run goes on
    assert first.stop() == 0  # the first panel releases the run as it goes (run_released)
    wait_text(page2, "#holder", "t.startsWith('nobody')", timeout=5000)
    assert "run_released" in text(page2, "#events")
    assert "running" in text(page2, "#run-title")  # the program goes on, unbound


def test_without_the_controllers_token_the_page_is_read_only_and_with_it_sends(
        browser, controllers, panels, shots, tmp_path):
    secret = tmp_path / "token"
    secret.write_text("s3cret-for-the-arm\n")
    controller = controllers(time_scale=1, token_file=str(secret))  # 12.8 s: still running at Stop
    watcher = panels(controller.address)  # no token: it may watch, not command
    operator = panels(controller.address, env={"ROBOLANG_CONTROLLER_TOKEN": "s3cret-for-the-arm"})
    page, errors = open_panel(browser, watcher)
    wait_text(page, "#access", "t === 'read-only: no token'")
    assert "--token-file" in page.get_attribute("#access", "title")
    for button in ("#btn-send", "#btn-home", "#btn-pause", "#btn-stop"):
        assert page.is_disabled(button), button
    assert "read-only: no token" in page.get_attribute("#btn-send", "title")
    seq = text(page, "#seq")
    wait_text(page, "#seq", f"t !== {json.dumps(seq)}")  # telemetry still flows
    reply = page.evaluate("fetch('/api/command/stop', {method: 'POST', headers: "
                          "{'Content-Type': 'application/json'}, body: '{}'}).then(r => r.json())")
    assert reply["ok"] is False and reply["error"]["code"] == "read_only"
    assert "no token" in reply["error"]["message"]
    page2, _ = open_panel(browser, operator)
    wait_text(page2, "#access", "t === 'control'")
    send_script(page2, SHORT)
    run_id = started_run(page2)
    name = "robolang panel " + operator.url.split("/")[2]
    wait_text(page, "#holder", f"t.includes({json.dumps(name)})")  # the watcher sees who
    wait_text(page, "#state", "t === 'running'")
    assert page.is_disabled("#btn-pause") and not page2.is_disabled("#btn-pause")
    shots(page, "read-only")
    page2.click("#btn-stop")
    page2.click("#confirm-yes")
    assert wait_run(controller.db, run_id, ("stopped",))["status"] == "stopped"
    assert errors == []


def test_a_wrong_token_is_shown_as_read_only_not_as_an_endless_reconnect(
        controllers, panels, tmp_path):
    import urllib.request

    secret = tmp_path / "token"
    secret.write_text("right\n")
    wrong = tmp_path / "wrong"
    wrong.write_text("wrong\n")
    controller = controllers(time_scale=8, token_file=str(secret))
    panel = panels(controller.address, "--token-file", str(wrong))
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        with urllib.request.urlopen(panel.url + "api/state", timeout=10) as answer:
            link = json.load(answer)["link"]
        if link["up"] and link.get("access"):
            break
        time.sleep(0.2)
    assert link["up"] and link["access"]["control"] is False and link["access"]["watch"]
    assert link["access"]["text"].startswith("read-only: the controller rejected the token")
    time.sleep(1.5)
    with urllib.request.urlopen(panel.url + "api/state", timeout=10) as answer:
        assert json.load(answer)["link"]["up"]  # it stays linked, watching


def test_run_history_reopens_a_runs_figures(browser, controllers, panels, shots):
    controller = controllers(time_scale=8)
    panel = panels(controller.address)
    page, _ = open_panel(browser, panel)
    send_script(page, SHORT)
    run_id = started_run(page)
    wait_text(page, "#run-title", "t.includes('completed')")
    page.wait_for_selector(f"#runs tr[data-run='{run_id}']")
    page.click(f"#runs tr[data-run='{run_id}']")
    wait_text(page, "#figures-title", f"t.startsWith('run {run_id} from the log (completed')")
    points = page.evaluate("document.getElementById('fig-joints').data[0].x.length")
    samples = run_row(controller.db, run_id)["samples"]
    assert 100 <= points <= samples
    shots(page, "history")
    page.click("#btn-live")
    assert text(page, "#figures-title") == "live"
