"""Who may use the panel's page: loopback by default (requests addressed to other host names
and cross-site requests refused), a panel token required beyond loopback (`--listen`)."""

from __future__ import annotations

import http.client
import os
import subprocess
import sys
import time

import pytest

from panel_harness import ROOT, PanelProcess, free_port


def ask(url: str, method: str = "GET", path: str = "/", headers: dict | None = None,
        body: bytes | None = None) -> http.client.HTTPResponse:
    host, port = url.split("/")[2].rsplit(":", 1)
    conn = http.client.HTTPConnection("127.0.0.1", int(port), timeout=10)
    conn.request(method, path, body=body, headers=headers or {})
    reply = conn.getresponse()
    reply.read_body = reply.read()
    conn.close()
    return reply


@pytest.fixture
def loopback_panel():
    panel = PanelProcess(f"127.0.0.1:{free_port()}")  # no controller needed for these
    yield panel
    panel.stop()


def test_loopback_panel_refuses_other_host_names_dns_rebinding(loopback_panel):
    port = loopback_panel.url.split(":")[2].rstrip("/")
    assert ask(loopback_panel.url, headers={"Host": f"127.0.0.1:{port}"}).status == 200
    assert ask(loopback_panel.url, headers={"Host": f"localhost:{port}"}).status == 200
    rebound = ask(loopback_panel.url, path="/api/state",
                  headers={"Host": f"attacker.example:{port}"})
    assert rebound.status == 403 and b"loopback names only" in rebound.read_body


def test_loopback_panel_refuses_commands_from_another_sites_page(loopback_panel):
    port = loopback_panel.url.split(":")[2].rstrip("/")
    host = f"127.0.0.1:{port}"
    forged = ask(loopback_panel.url, "POST", "/api/command/stop", body=b"{}",
                 headers={"Host": host, "Origin": "http://attacker.example",
                          "Content-Type": "text/plain"})
    assert forged.status == 403 and b"another site" in forged.read_body
    own = ask(loopback_panel.url, "POST", "/api/command/stop", body=b"{}",
              headers={"Host": host, "Origin": f"http://{host}"})
    assert own.status == 503  # passed the guard; the controller is unreachable


def test_listen_beyond_loopback_without_a_panel_token_is_refused():
    done = subprocess.run([sys.executable, "-m", "runtime.cli.main", "panel", "--listen",
                           "0.0.0.0", "--http", "0"], cwd=ROOT, capture_output=True, text=True,
                          timeout=60, env={k: v for k, v in os.environ.items()
                                           if k != "ROBOLANG_PANEL_TOKEN"})
    assert done.returncode == 2
    assert "--panel-token-file" in done.stderr and "Traceback" not in done.stderr


def test_listen_beyond_loopback_with_a_panel_token_warns_and_asks_for_it(tmp_path):
    secret = tmp_path / "panel-token"
    secret.write_text("open-sesame\n")
    panel = PanelProcess(f"127.0.0.1:{free_port()}", "--listen", "0.0.0.0",
                         "--panel-token-file", str(secret))
    try:
        port = panel.url.split(":")[2].rstrip("/")
        headers = {"Host": f"cell-7.example:{port}"}  # any name: the token guards it
        denied = ask(panel.url, path="/api/state", headers=headers)
        assert denied.status == 401 and b"?token=" in denied.read_body
        assert ask(panel.url, path="/?token=wrong", headers=headers).status == 401
        first = ask(panel.url, path="/?token=open-sesame", headers=headers)
        assert first.status == 303 and first.getheader("Location") == "/"
        cookie = first.getheader("Set-Cookie")
        assert "HttpOnly" in cookie and "SameSite=Strict" in cookie
        again = ask(panel.url, path="/api/state",
                    headers={**headers, "Cookie": cookie.split(";")[0]})
        assert again.status == 200 and b'"link"' in again.read_body
    finally:
        assert panel.stop() == 0


def test_listen_beyond_loopback_prints_a_warning(tmp_path):
    secret = tmp_path / "panel-token"
    secret.write_text("open-sesame\n")
    proc = subprocess.Popen([sys.executable, "-m", "runtime.cli.main", "panel", "--listen",
                             "0.0.0.0", "--http", "0", "--panel-token-file", str(secret),
                             "--controller", f"127.0.0.1:{free_port()}"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        line = ""
        while time.monotonic() < deadline and "warning" not in line:
            line = proc.stderr.readline()
            if not line:
                break
        assert "reachable from other machines" in line and "token" in line
    finally:
        proc.terminate()
        proc.wait(15)
