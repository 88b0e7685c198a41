"""Language server latency: from a change to its language diagnostics and to its motion ones.

Run: python benchmarks/bench_lsp.py [--sizes 100,1000,10000] [--repeats 3]
Starts the real `robolang lsp` over stdio with pygls's client, opens a generated program
(benchmarks/bench_check.generate) of each size, then changes one line and times, on the
client's clock, the arrival of the server's `robolang/checked` notifications: phase
"language" (parse, names, units: goal under 50 ms for 1,000 lines) and phase "motion" (reach,
paths, timing in the worker; includes the pause before it starts, printed). Best of several
changes (the machine is shared and noisy).
"""

from __future__ import annotations

import argparse
import asyncio
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_check import generate  # noqa: E402


async def measure(sizes: list[int], repeats: int, delay: float, tmp: Path) -> list[tuple]:
    from lsprotocol import types
    from pygls.lsp.client import LanguageClient
    from pygls.uris import from_fs_path

    client = LanguageClient("bench", "1")
    arrived: list[tuple[float, dict]] = []
    event = asyncio.Event()

    @client.feature("robolang/checked")
    def checked(*args):
        params = args[-1]
        arrived.append((time.perf_counter(), params if isinstance(params, dict) else
                        {k: getattr(params, k) for k in ("uri", "version", "phase", "seconds")}))
        event.set()

    @client.feature(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    def diagnostics(*args):  # the checked notifications carry what the benchmark needs
        pass

    await client.start_io(sys.executable, "-m", "runtime.cli.main", "lsp", cwd=str(ROOT),
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    await client.initialize_async(types.InitializeParams(
        capabilities=types.ClientCapabilities(), initialization_options={"motionDelay": delay}))
    client.initialized(types.InitializedParams())

    async def wait(uri, version, phase):
        while True:
            for when, item in arrived:
                if item["uri"] == uri and item["version"] == version and item["phase"] == phase:
                    return when, item
            event.clear()
            await asyncio.wait_for(event.wait(), 600)

    rows = []
    for size in sizes:
        path = tmp / f"bench_{size}.robot"
        text = generate(size)
        uri = from_fs_path(str(path))
        client.text_document_did_open(types.DidOpenTextDocumentParams(
            text_document=types.TextDocumentItem(uri=uri, language_id="robolang", version=1, text=text)))
        await wait(uri, 1, "motion")  # warm: the worker has imported everything
        old_text = "SPEED 50"
        language, motion, server_language = [], [], []
        line = text.count("\n", 0, text.index("SPEED 50"))
        for k in range(repeats):
            version = k + 2
            # Near the top and changing the line's length: every later line moves (worst case
            # for the incremental parse, which must move their trees).
            new = "SPEED 5" if k % 2 == 0 else "SPEED 50"
            started = time.perf_counter()
            client.text_document_did_change(types.DidChangeTextDocumentParams(
                text_document=types.VersionedTextDocumentIdentifier(uri=uri, version=version),
                content_changes=[types.TextDocumentContentChangePartial(
                    range=types.Range(start=types.Position(line=line, character=0),
                                      end=types.Position(line=line, character=len(old_text))),
                    text=new)]))
            old_text = new
            when, item = await wait(uri, version, "language")
            language.append(when - started)
            server_language.append(item["seconds"])
            when, _ = await wait(uri, version, "motion")
            motion.append(when - started)
        rows.append((size, min(language), min(server_language), min(motion)))
    await client.shutdown_async(None)
    client.exit(None)
    await client.stop()
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="100,1000,10000")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--motion-delay", type=float, default=0.4,
                        help="the server's pause before the motion check (default: its default)")
    args = parser.parse_args()
    import tempfile

    sizes = [int(s) for s in args.sizes.split(",")]
    with tempfile.TemporaryDirectory() as tmp:
        rows = asyncio.run(measure(sizes, args.repeats, args.motion_delay, Path(tmp)))
    print(f"robolang lsp: change -> diagnostics, best of {args.repeats} changes "
          f"(motion pause {args.motion_delay * 1000:.0f} ms, included in the motion time)")
    print(f"{'lines':>7} {'language (client)':>18} {'language (server)':>18} {'motion (client)':>16}")
    for size, language, server, motion in rows:
        print(f"{size:>7} {language * 1000:>15.1f} ms {server * 1000:>15.1f} ms "
              f"{motion * 1000:>13.1f} ms")


if __name__ == "__main__":
    main()
