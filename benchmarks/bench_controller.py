"""Controller figures: loop lateness (with and without 1,000 watchers), the tick rate it keeps
at 1-100 × real time, log throughput.

    python benchmarks/bench_controller.py [--quick] [--watchers N]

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
        for key, _ in sel.select(0.05):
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
    print(json.dumps({"frames": received, "lost": lost}), flush=True)
    for s in socks:
        s.close()


def _submit_until(ctl, client, source: str, window: float) -> None:
    """Programs back to back until `window` seconds of wall time have passed."""
    end = time.perf_counter() + window
    while time.perf_counter() < end:
        started = client.request("submit", source=source, bind=False, timeout=60)
        run_id = started["run_id"]
        while (ctl.runner.snapshot.get("last_run") or {}).get("run") != run_id and \
                time.perf_counter() < end:
            time.sleep(0.01)


def measure(scale: float, watchers: int, source: str, robot, window: float) -> dict:
    from runtime.controller.app import Controller, Options
    from runtime.controller.client import Client

    with tempfile.TemporaryDirectory() as tmp:
        ctl = Controller(robot, Options(db=os.path.join(tmp, "b.db"), time_scale=scale,
                                        arm="ideal", max_connections=watchers + 64)).start()
        gc.freeze()  # as the CLI does: startup objects are never scanned again
        proc = None
        try:
            if watchers:
                proc = subprocess.Popen([sys.executable, __file__, "--swarm",
                                         str(ctl.address[1]), str(watchers),
                                         str(window + 30)], stdout=subprocess.PIPE, text=True)
                json.loads(proc.stdout.readline())
                deadline = time.monotonic() + 30
                while ctl.stream.subscribers < watchers and time.monotonic() < deadline:
                    time.sleep(0.05)
            with Client(*ctl.address) as client:
                stats = ctl.runner.stats
                stats.recent.clear()
                stats.max_late = stats.max_work = 0.0
                ticks0, wall0 = stats.ticks, time.perf_counter()
                _submit_until(ctl, client, source, window)
                wall = time.perf_counter() - wall0
                status = client.request("status")
            out = {"scale": scale, "watchers": watchers, "subscribed": ctl.stream.subscribers,
                   "target_hz": round(scale / ctl.runner.period),
                   "achieved_hz": round((stats.ticks - ticks0) / wall), **stats.summary(),
                   "log_dropped": ctl.log.dropped, "buffered_kib": status["buffered_bytes"] // 1024}
        finally:
            if proc is not None:
                proc.kill()
                proc.wait()
                proc.stdout.close()
            ctl.close()
    return out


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


def bare_sleep_loop(period: float = 0.01, ticks: int = 1500) -> dict:
    """The machine's own jitter: a loop that only sleeps to absolute deadlines, like the
    controller's, with no work. Its lateness is the floor the controller cannot beat here."""
    deadline = time.perf_counter()
    late = []
    for _ in range(ticks):
        late.append(max(0.0, time.perf_counter() - deadline))
        deadline += period
        delay = deadline - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
    late.sort()
    return {"case": "bare sleep loop, 100 Hz", "late_ms_p50": round(late[len(late) // 2] * 1e3, 3),
            "late_ms_p99": round(late[int(0.99 * len(late))] * 1e3, 3), "late_ms_max": round(late[-1] * 1e3, 3)}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--watchers", type=int, default=1000,
                        help="watchers for the lateness comparison (default %(default)s)")
    parser.add_argument("--window", type=float, default=10.0, help="s of wall time per case")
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
    print(bare_sleep_loop(ticks=500 if args.quick else 1500), flush=True)
    cases = [(1.0, 0), (1.0, args.watchers), (20.0, 0), (100.0, 0)]
    if args.quick:
        cases = [(1.0, 0), (1.0, min(args.watchers, 200)), (100.0, 0)]
    for scale, watchers in cases:
        print(measure(scale, watchers, source, robot, window), flush=True)
    print(_log_throughput(50_000 if args.quick else 200_000), flush=True)


if __name__ == "__main__":
    main()
