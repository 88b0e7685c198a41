"""Controller figures: loop lateness (with and without 1,000 watchers), the tick rate it keeps
at 1-100 × real time, log throughput.

    python benchmarks/bench_controller.py [--quick] [--watchers N] [--pairs N] [--window S]
                                          [--no-realtime] [--lateness-only]

Lateness is compared in alternating pairs of runs at 1 × (none, N watchers, N, none, ...),
each with the 1-minute load average it started at, and a verdict with the rule it applies
(see `paired`: conclusive when 3 pairs or more agree and every run kept its pace). `--no-realtime` measures the fallback where SCHED_FIFO is not permitted.

The loop runs in this process with the ideal arm (the arm's own cost is not measured), the
checker in its worker process, and the interpreter switch interval the CLI sets (1 ms). Each
case runs programs back to back for a fixed window of wall time (a fast run at 100 × ends in
a fraction of a second: one run alone is too short to measure). Watchers are raw subscribers
in a separate process (`--swarm`), each taking every sample and pinging every heartbeat, so
their own reading costs this process nothing.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import subprocess
import sys
import tempfile
import threading
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, ROOT)


def swarm(port: int, count: int, seconds: float) -> None:
    """A separate process: `count` watchers subscribed live to every sample, read and dropped.
    Prints one JSON line when all are subscribed, and one with what they received at the end."""
    import selectors
    import socket

    try:
        import resource
        soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
        resource.setrlimit(resource.RLIMIT_NOFILE, (min(hard, max(soft, count + 64)), hard))
    except (ImportError, ValueError, OSError):
        pass
    sel = selectors.DefaultSelector()
    socks = []
    for _ in range(count):
        s = socket.create_connection(("127.0.0.1", port), timeout=30)
        s.sendall(b'{"id":1,"cmd":"subscribe"}\n')
        s.setblocking(False)
        sel.register(s, selectors.EVENT_READ)
        socks.append(s)
    print(json.dumps({"subscribed": count}), flush=True)
    sel.register(sys.stdin, selectors.EVENT_READ, "parent")  # a line (or its end): report, stop
    received = lost = 0
    end = time.monotonic() + seconds
    next_ping = time.monotonic()
    while time.monotonic() < end:
        if time.monotonic() >= next_ping:
            for s in socks:
                try:
                    s.send(b'{"cmd":"ping"}\n')
                except OSError:
                    pass
            next_ping = time.monotonic() + 0.9  # the heartbeat is 1 s
        events = sel.select(0.05)
        if any(key.data == "parent" for key, _ in events):
            break
        for key, _ in events:
            try:
                data = key.fileobj.recv(1 << 20)
            except BlockingIOError:
                continue
            except OSError:
                data = b""
            if not data:
                sel.unregister(key.fileobj)
                lost += 1
            received += data.count(b"\n")
    print(json.dumps({"frames": received, "lost": lost, "open": count - lost}), flush=True)
    for s in socks:
        s.close()


def _status(ctl) -> dict:
    from runtime.controller.client import Client

    with Client(*ctl.address, timeout=30) as client:
        return client.request("status", timeout=30)


def _submit_until(ctl, client, source: str, window: float) -> None:
    """Programs back to back until `window` seconds of wall time have passed."""
    end = time.perf_counter() + window
    while time.perf_counter() < end:
        started = client.request("submit", source=source, bind=False, timeout=60)
        run_id = started["run_id"]
        while (ctl.runner.snapshot.get("last_run") or {}).get("run") != run_id and \
                time.perf_counter() < end:
            time.sleep(0.01)


def measure(scale: float, watchers: int, source: str, robot, window: float,
            realtime: bool = True) -> dict:
    from runtime.controller.app import Controller, Options
    from runtime.controller.client import Client

    load = round(os.getloadavg()[0], 2)
    with tempfile.TemporaryDirectory() as tmp:
        ctl = Controller(robot, Options(db=os.path.join(tmp, "b.db"), time_scale=scale,
                                        arm="ideal", max_connections=watchers + 64,
                                        realtime=realtime)).start()
        gc.freeze()  # as the CLI does: startup objects are never scanned again
        proc = None
        swarm_report: dict = {}
        try:
            if watchers:
                proc = subprocess.Popen([sys.executable, __file__, "--swarm",
                                         str(ctl.address[1]), str(watchers),
                                         str(window + 60)], stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE, text=True)
                json.loads(proc.stdout.readline())
                deadline = time.monotonic() + 30
                while _status(ctl)["subscribers"] < watchers and time.monotonic() < deadline:
                    time.sleep(0.2)
            with Client(*ctl.address) as client:
                # this harness runs in the loop's process: its threads take the interpreter
                # lock too, so they are scheduled as the controller's own are (sched.py)
                for thread in (threading.main_thread(), client._reader, client._pinger):
                    if thread is not None:
                        ctl.scheduling.adopt(thread)
                stats = ctl.runner.stats
                stats.recent.clear()
                stats.max_late = stats.max_work = 0.0
                ticks0, wall0 = stats.ticks, time.perf_counter()
                _submit_until(ctl, client, source, window)
                ticks, wall = stats.ticks - ticks0, time.perf_counter() - wall0
                summary = stats.summary()
                status = client.request("status")
            if proc is not None:
                proc.stdin.write("report\n")
                proc.stdin.flush()
                swarm_report = json.loads(proc.stdout.readline())
            out = {"scale": scale, "watchers": watchers, "subscribed": status["subscribers"],
                   "load_1min": load, "sched": status["loop"]["sched"],
                   "target_hz": round(scale / ctl.runner.period),
                   "achieved_hz": round(ticks / wall), **summary,
                   "log_dropped": ctl.log.dropped, "buffered_kib": status["buffered_bytes"] // 1024}
            if swarm_report:  # frames each watcher took (samples and events, whole test)
                out["frames_per_watcher"] = swarm_report["frames"] // max(1, watchers)
                out["watchers_lost"] = swarm_report["lost"]
        finally:
            if proc is not None:
                proc.kill()
                proc.wait()
                proc.stdout.close()
                proc.stdin.close()
            ctl.close()
    return out


SAME_FACTOR, SAME_SLACK_MS = 1.5, 0.1  # "where it is with none": ≤ 1.5 × it + a slack...


def same(with_watchers: float, without: float, floor: float = 0.0) -> bool:
    """...of 0.1 ms, or the machine's own figure (the bare sleep loop's) if that is more: a
    difference a loop doing nothing shows too says nothing about the watchers."""
    return with_watchers <= SAME_FACTOR * without + max(SAME_SLACK_MS, floor)


def paired(robot, source: str, watchers: int, pairs: int, window: float,
           realtime: bool, floor: dict) -> dict:
    """Alternating runs at 1 ×, none then N watchers, then N then none, ...: slow drifts in
    the machine's load fall on both sides alike. Prints each run; returns the verdict."""
    runs: dict[int, list[dict]] = {0: [], watchers: []}
    for pair in range(pairs):
        order = (0, watchers) if pair % 2 == 0 else (watchers, 0)
        for count in order:
            result = measure(1.0, count, source, robot, window, realtime)
            runs[count].append(result)
            print({"pair": pair + 1, **result}, flush=True)
    cores = os.cpu_count() or 1
    loads = [r["load_1min"] for rs in runs.values() for r in rs]
    met = [all(same(busy[k], quiet[k], floor[k])
               for k in ("late_ms_p50", "late_ms_p99", "late_ms_max"))
           for quiet, busy in zip(runs[0], runs[watchers])]
    kept_pace = all(r["achieved_hz"] == r["target_hz"] and r["resyncs"] == 0
                    for rs in runs.values() for r in rs)

    def median(values: list[float]) -> float:
        values = sorted(values)
        return values[len(values) // 2]

    verdict = {
        "case": f"1 x, none vs {watchers} watchers, {pairs} alternating pairs of {window:g} s",
        "sched": runs[0][0]["sched"],
        "p50_ms_median": [median([r["late_ms_p50"] for r in runs[0]]),
                          median([r["late_ms_p50"] for r in runs[watchers]])],
        "p99_ms_median": [median([r["late_ms_p99"] for r in runs[0]]),
                          median([r["late_ms_p99"] for r in runs[watchers]])],
        "max_ms_worst": [max(r["late_ms_max"] for r in runs[0]),
                         max(r["late_ms_max"] for r in runs[watchers])],
        "pairs_met": f"{sum(met)}/{pairs}", "kept_pace": kept_pace,
        "load_1min": [min(loads), max(loads)], "cores": cores,
        "quiet_machine": max(loads) < cores,
        "conclusive": pairs >= 3 and kept_pace and (all(met) or not any(met)),
    }
    # The rule. A pair meets the goal when p50, p99 and max with watchers are each at most
    # 1.5 x the no-watcher figure of the same pair + 0.1 ms or the bare sleep loop's figure
    # measured just before, whichever is more (`same`). The runs of a pair are adjacent
    # and their order alternates, so a machine whose load drifts weighs on both sides alike.
    # The measurement is conclusive when there are 3 pairs or more, every run kept the 100 Hz
    # pace (no resync), and the pairs agree (all met, or none): when the other work on the
    # machine is what decides, it decides at random and the pairs disagree. `quiet_machine`
    # (load below the number of cores throughout) is said separately.
    verdict["goal_met"] = verdict["conclusive"] and all(met)
    return verdict


def _log_throughput(rows: int) -> dict:
    from runtime.controller.log import LogWriter, recover

    body = ('{"event":"telemetry","seq":0,"t":1.0,"state":"running","run":1,"line":12,'
            '"tau":1.0,"rate":1.0,"q_ref":[0.1,2.099283,-1.658412,-1.550027,0.0],'
            '"q":[0.1,2.099283,-1.658412,-1.550027,0.0],"tip_mm":[169.075,0.0,504.222],'
            '"tip_error_mm":0.0,"gripper_ref_mm":60.0,"gripper_mm":60.0}')
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "t.db")
        recover(path)
        log = LogWriter(path)
        start = time.perf_counter()
        for seq in range(rows):
            log.record("telemetry", seq, 1, None, body)
        queued = time.perf_counter() - start
        log.barrier(120)
        total = time.perf_counter() - start
        log.close()
    return {"rows": rows, "enqueue_us_per_row": round(queued / rows * 1e6, 2),
            "rows_per_s": round(rows / total), "max_commit_ms": round(log.max_commit_s * 1e3, 1),
            "dropped": log.dropped}


def bare_sleep_loop(period: float = 0.01, ticks: int = 1500, realtime: bool = True) -> dict:
    """The machine's own jitter: a loop that only sleeps to absolute deadlines, like the
    controller's, with no work, on a thread scheduled as the controller's loop is. Its
    lateness is the floor the controller cannot beat here."""
    import threading

    from runtime.controller import sched

    late: list[float] = []
    got = {"sched": "normal"}

    def loop() -> None:
        if realtime:
            got["sched"] = sched.Scheduling().promote(threading.get_native_id())
        deadline = time.perf_counter()
        for _ in range(ticks):
            late.append(max(0.0, time.perf_counter() - deadline))
            deadline += period
            delay = deadline - time.perf_counter()
            if delay > 0:
                time.sleep(delay)

    load = round(os.getloadavg()[0], 2)
    thread = threading.Thread(target=loop)
    thread.start()
    thread.join()
    late.sort()
    return {"case": "bare sleep loop, 100 Hz", "sched": got["sched"], "load_1min": load,
            "late_ms_p50": round(late[len(late) // 2] * 1e3, 3),
            "late_ms_p99": round(late[int(0.99 * len(late))] * 1e3, 3),
            "late_ms_max": round(late[-1] * 1e3, 3)}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--watchers", type=int, default=1000,
                        help="watchers for the lateness comparison (default %(default)s)")
    parser.add_argument("--pairs", type=int, default=3,
                        help="alternating no-watcher / watcher runs (default %(default)s)")
    parser.add_argument("--window", type=float, default=8.0, help="s of wall time per run")
    parser.add_argument("--no-realtime", action="store_true",
                        help="leave the loop's thread in the normal scheduling class")
    parser.add_argument("--lateness-only", action="store_true",
                        help="only the paired lateness comparison")
    parser.add_argument("--swarm", nargs=3, metavar=("PORT", "N", "S"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.swarm:
        swarm(int(args.swarm[0]), int(args.swarm[1]), float(args.swarm[2]))
        return
    sys.setswitchinterval(0.001)
    from kinematics import load_robot

    robot = load_robot(None)
    source = open(os.path.join(ROOT, "examples", "pick_and_place.robot")).read()  # 24.1 s
    window = 4.0 if args.quick else args.window
    realtime = not args.no_realtime
    floor = bare_sleep_loop(ticks=500 if args.quick else 1500, realtime=realtime)
    print(floor, flush=True)
    watchers = min(args.watchers, 200) if args.quick else args.watchers
    pairs = 1 if args.quick else args.pairs
    print(paired(robot, source, watchers, pairs, window, realtime, floor), flush=True)
    print(bare_sleep_loop(ticks=500 if args.quick else 1500, realtime=realtime), flush=True)
    if args.lateness_only:
        return
    for scale in (20.0, 100.0):
        print(measure(scale, 0, source, robot, 4.0, realtime), flush=True)
    print(_log_throughput(50_000 if args.quick else 200_000), flush=True)


if __name__ == "__main__":
    main()
