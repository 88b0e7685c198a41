"""Live decisions on the controller (issue 13): how long the arm is held while the rest of a
program is re-planned, when a WAIT times out into its ON TIMEOUT branch or a read comes out
otherwise than planned.

Run: python benchmarks/bench_live.py [N]   (N decisions of each kind, default 20)
A controller in this process, at 10 × real time, ideal arm, with the checker in its worker
process (as `robolang controller` runs it). Each pass of the program waits for a part (a WAIT
IN[1] that times out after 1 s, 0.1 s of wall time, so its ON TIMEOUT branch runs live), then
reads IN[2] after a FINE move; the bench flips IN[2] after each timeout's re-plan, so every read is decided
otherwise than that plan took. Prints, for each kind, the time the arm was held per decision
(`latency_s` of each `replanned` event: from the decision to the rest spliced in) as p50 / p90
/ max. A WAIT with a TIMEOUT has its timeout's rest planned while it holds the arm, so a
timeout that comes after that goes on at once.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from kinematics import load_robot  # noqa: E402
from runtime.controller.app import Controller, Options  # noqa: E402
from runtime.controller.client import Client  # noqa: E402

PROGRAM = """\
SPEED 60
POS above = XYZPR(300, 0, 250, -90, 0)
FOR i = 1 TO {n}
  WAIT IN[1] ON TIMEOUT 1 s
  ON TIMEOUT
    MOVEJ JOINTS(10, 95, -90, -80, 0)
  END
  MOVES above
  IF IN[2] THEN
    MOVEJ JOINTS(-20, 95, -90, -80, 0)
  ELSE
    MOVEJ JOINTS(20, 95, -90, -80, 0)
  END
END
HOME
"""


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 20
    robot = load_robot(None)
    with tempfile.TemporaryDirectory() as tmp:
        ctl = Controller(robot, Options(db=str(Path(tmp) / "log.db"), time_scale=10.0,
                                        arm="ideal", realtime=False)).start()
        try:
            latencies = run(ctl, n)
        finally:
            ctl.close()
    lines = PROGRAM.format(n=n).count("\n")
    print(f"live decisions of a {lines}-line program, {n} passes; checker in its worker process")
    for kind, label in (("timeout", "WAIT timed out (rest planned while it held)"),
                        ("read", "read decided otherwise")):
        held = sorted(latencies.get(kind, []))
        if not held:
            print(f"  {label}: none")
            continue
        p90 = held[min(len(held) - 1, int(0.9 * len(held)))]
        print(f"  {label}: {len(held)}, arm held p50 {statistics.median(held) * 1e3:.1f} ms, "
              f"p90 {p90 * 1e3:.1f} ms, max {held[-1] * 1e3:.1f} ms")


def run(ctl: Controller, n: int) -> dict[str, list[float]]:
    """The held times (s) of the run's re-plans, by what was decided."""
    latencies: dict[str, list[float]] = {}
    kinds: dict[int, str] = {}  # decision serial -> kind
    flip = True
    with Client(*ctl.address) as client:
        client.request("subscribe", telemetry=False)
        client.request("submit", source=PROGRAM.format(n=n), filename="live.robot", bind=False)
        deadline = time.monotonic() + 60 + 10 * n
        while time.monotonic() < deadline:
            event = client.next_event(timeout=1.0)
            if not event:
                continue
            kind = event.get("event")
            if kind == "decision":
                kinds[event["serial"]] = "timeout" if "timed out" in event["what"] else "read"
            elif kind == "replanned":
                decided = kinds.get(event["serial"], "read")
                latencies.setdefault(decided, []).append(event["latency_s"])
                if decided == "timeout":  # the rest read IN[2] as it was: change it before the IF
                    client.request("set_input", channel=2, on=flip)
                    flip = not flip
            elif kind in ("run_completed", "run_stopped", "run_faulted"):
                if kind != "run_completed":
                    print(f"run ended {kind}: {event.get('reason')}")
                break
    return latencies


if __name__ == "__main__":
    main()
