"""Panel figures: the telemetry rate the page keeps up with, tick-to-page latency, panel CPU.

    python benchmarks/bench_panel.py [--quick]

Real processes, as an operator runs them: `robolang controller --arm ideal --time-scale F`,
`robolang panel`, and the page in headless Debian Chromium (Playwright). The program
(examples/pick_and_place.robot, 24.11 s planned) is sent from the page. Every telemetry sample
carries `wall`, the controller's clock when its tick built it; the page stamps each sample when
its numbers are written (window.panelStats.shown). Latency = page stamp - `wall` for the same
sequence number (same machine, same clock): from the controller's tick to the number on the
page. A direct subscriber in this process collects the run's sequence numbers and `wall`s (the
telemetry rate is samples over the span of their `wall`s). CPU = the panel process's
user + system time over the run's wall time (100 % = one core).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, ".."))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "panel"))

from panel_harness import ROOT, ControllerProcess, PanelProcess, launch_browser  # noqa: E402

PROGRAM = os.path.join(ROOT, "examples", "pick_and_place.robot")


def cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as handle:
        fields = handle.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class Stamper(threading.Thread):
    """Subscribes directly to the controller: the run's sequence numbers and their `wall`s."""

    def __init__(self, address: str) -> None:
        super().__init__(daemon=True)
        from runtime.controller.client import Client

        host, port = address.rsplit(":", 1)
        self.client = Client(host, int(port), name="bench stamper")
        self.client.request("subscribe")
        self.ticked: dict[int, float] = {}  # seq -> the controller's `wall` of its tick
        self.runs: dict[int, list[int]] = {}
        self.ended = threading.Event()

    def run(self) -> None:
        from runtime.controller.client import LinkError

        try:
            while True:
                event = self.client.next_event(timeout=1.0)
                if event is None:
                    continue
                if event.get("event") == "telemetry":
                    self.ticked[event["seq"]] = event["wall"]
                    if event.get("run") is not None:
                        self.runs.setdefault(event["run"], []).append(event["seq"])
                elif event.get("event") in ("run_completed", "run_stopped", "run_faulted"):
                    self.ended.set()
        except LinkError:
            return


def pct(values: list[float], q: float) -> float:
    values = sorted(values)
    return values[min(len(values) - 1, int(q * len(values)))] if values else float("nan")


def measure(browser, tmp: str, scale: float) -> dict:
    controller = ControllerProcess(os.path.join(tmp, f"bench{scale:g}.db"), time_scale=scale).start()
    panel = PanelProcess(controller.address)
    stamper = Stamper(controller.address)
    stamper.start()
    page = browser.new_page(viewport={"width": 1500, "height": 1300})
    try:
        page.goto(panel.url)
        page.wait_for_function("document.getElementById('link').classList.contains('up')",
                               timeout=30000)
        with open(PROGRAM, encoding="utf-8") as handle:
            page.fill("#script", handle.read())
        received0 = int(page.eval_on_selector("#received", "e => e.textContent"))
        cpu0, wall0 = cpu_seconds(panel.pid), time.time()
        page.click("#btn-send")
        if not stamper.ended.wait(600):
            raise RuntimeError("the run did not end")
        wall, cpu = time.time() - wall0, cpu_seconds(panel.pid) - cpu0
        page.wait_for_function("document.getElementById('progress').textContent.startsWith('100 %')",
                               timeout=60000)
        shown = page.evaluate("window.panelStats.shown")
        draws = page.evaluate("window.panelStats.draws")
        received = int(page.eval_on_selector("#received", "e => e.textContent")) - received0
    finally:
        page.close()
        panel.stop()
        stamper.client.close()
        controller.stop()
    run_seqs = next(iter(stamper.runs.values()))
    in_run = set(run_seqs)
    latencies = [ms / 1000.0 - stamper.ticked[seq] for seq, ms in shown if seq in in_run]
    duration = (stamper.ticked[run_seqs[-1]] - stamper.ticked[run_seqs[0]]) or float("nan")
    updates = sum(1 for seq, _ in shown if seq in in_run)
    return {"scale": scale, "rate": len(run_seqs) / duration, "samples": len(run_seqs),
            "received": received, "updates_per_s": updates / duration, "draws": draws,
            "lat_p50": statistics.median(latencies) * 1000, "lat_p95": pct(latencies, 0.95) * 1000,
            "lat_max": max(latencies) * 1000, "last_shown": shown[-1][0] >= run_seqs[-1],
            "cpu": 100.0 * cpu / wall}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one time scale only")
    args = parser.parse_args()
    import tempfile

    from playwright.sync_api import sync_playwright

    scales = (10.0,) if args.quick else (1.0, 5.0, 20.0)
    print("panel: page in headless Chromium, program pick_and_place.robot (24.11 s planned), "
          "controller --arm ideal")
    print(f"{'time scale':>10} {'telemetry/s':>12} {'to panel':>13} {'page upd/s':>10} "
          f"{'tick->page p50/p95/max ms':>26} {'last shown':>10} "
          f"{'panel CPU':>9}")
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as playwright:
        browser = launch_browser(playwright)
        try:
            for scale in scales:
                r = measure(browser, tmp, scale)
                print(f"{r['scale']:>10g} {r['rate']:>12.0f} {r['received']:>6}/{r['samples']:<6} "
                      f"{r['updates_per_s']:>10.1f} "
                      f"{r['lat_p50']:>12.1f} /{r['lat_p95']:>6.1f} /{r['lat_max']:>6.1f} "
                      f"{'yes' if r['last_shown'] else 'NO':>10} {r['cpu']:>8.1f}%", flush=True)
        finally:
            browser.close()
    print("to panel: telemetry samples the panel counted from send to end (idle ones "
          "included) / the run's samples: >= means none missed; page upd/s: number updates "
          "written on the page (each with the newest sample); last shown: the run's final "
          "sample reached the page's numbers; tick->page: from the controller's tick (the "
          "sample's `wall`) to its number written on the page")
    return 0


if __name__ == "__main__":
    sys.exit(main())
