"""The panel's web server: one page, its static files, a WebSocket of live updates, a small
JSON API that forwards the operator's commands to the controller.

Starlette on uvicorn. The page's Plotly comes from the installed plotly wheel (its bundled
plotly.min.js): nothing is fetched from the network at run time.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import asyncio
import contextlib
import json
from pathlib import Path

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, Response
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles
from starlette.websockets import WebSocket, WebSocketDisconnect

from .link import Address, ControllerLink, Refused, Unreachable
from .model import PanelModel
from .runs import check_script, plan_path, run_figures

if TYPE_CHECKING:
    from kinematics.robot import RobotModel

STATIC = Path(__file__).parent / "static"
PUSH_INTERVAL_S = 1 / 30  # at most 30 updates a second to each page
STATUS_EVERY_S = 1.0
COMMANDS = {"submit", "pause", "resume", "stop", "home"}
MAX_BODY = 1 << 20


def plotly_js() -> Path | None:
    """plotly.min.js inside the installed plotly package."""
    import plotly

    path = Path(plotly.__file__).parent / "package_data" / "plotly.min.js"
    return path if path.is_file() else None


class Panel:
    """The link, the model and their background tasks, for the app's lifetime."""

    def __init__(self, robot: RobotModel, address: Address, name: str = "robolang panel",
                 token: str | None = None) -> None:
        self.robot, self.address, self.name, self.token = robot, address, name, token
        self._model: PanelModel | None = None  # both made by `start`, inside the event loop
        self._link: ControllerLink | None = None
        self._tasks: list[asyncio.Task] = []

    @property
    def model(self) -> PanelModel:
        if self._model is None:
            raise RuntimeError("the panel has not been started")
        return self._model

    @property
    def link(self) -> ControllerLink:
        if self._link is None:
            raise RuntimeError("the panel has not been started")
        return self._link

    async def start(self) -> None:
        self._model = PanelModel(self.robot, str(self.address), self._new_run)
        self._link = ControllerLink(self.address, self.name, self.model.on_event,
                                    self.model.set_link, self._connected, self.token)
        self._tasks = [asyncio.create_task(self.link.run()),
                       asyncio.create_task(self._poll_status()),
                       asyncio.create_task(asyncio.to_thread(_warm_checker))]

    async def stop(self) -> None:
        run = self.model.run
        if run is not None and run.holder == self.model.link.get("conn") and \
                self.link.access.control:
            await self.link.release_and_close()  # the program goes on without this panel
        else:
            self.link.close()
        for task in self._tasks:
            task.cancel()
        await asyncio.gather(*self._tasks, return_exceptions=True)

    async def _connected(self, link: ControllerLink, hello: dict) -> int | None:
        """Where to subscribe from: after the last number seen (a reconnect catches up from
        the log), else the start of the open run (its plots from the beginning), else live."""
        status = await link.request("status")
        self.model.set_status(status)
        if self.model.last_seq is not None:
            return self.model.last_seq + 1
        if status.get("run"):
            runs = (await link.request("runs", limit=1)).get("runs") or []
            if runs and runs[0].get("id") == status["run"].get("id"):
                return runs[0].get("first_seq")
        return None

    async def _poll_status(self) -> None:
        while True:
            await asyncio.sleep(STATUS_EVERY_S)
            if self.link.up:
                with contextlib.suppress(Unreachable, Refused):
                    self.model.set_status(await self.link.request("status"))

    def _new_run(self, run_id: int) -> None:
        self._tasks.append(asyncio.create_task(self._fetch_run(run_id)))

    async def _fetch_run(self, run_id: int) -> None:
        for _ in range(20):
            try:
                details = (await self.link.request("runs", run_id=run_id))["run"]
                break
            except (Unreachable, Refused):
                await asyncio.sleep(0.5)
        else:
            return
        path = None
        if details.get("source") and details.get("kind") == "program":
            path = await asyncio.to_thread(plan_path, self.robot, details["source"],
                                           details.get("filename") or "<submitted>")
        self.model.set_run_details(run_id, details, path)

    async def command(self, cmd: str, body: dict) -> tuple[int, dict]:
        access = self.link.access
        if self.link.up and not access.control:  # said here, not as the controller's refusal
            return 200, {"ok": False, "error": {"code": "read_only", "message": access.text}}
        fields: dict = {}
        if cmd == "submit":
            fields = {"source": str(body.get("source", "")),
                      "filename": str(body.get("filename") or "panel.robot"),
                      "home_first": bool(body.get("home_first", False)), "bind": True}
        elif cmd == "home":
            fields = {"bind": True}
        try:
            return 200, await self.link.request(cmd, timeout=90.0, **fields)
        except Refused as exc:
            return 200, {"ok": False, "error": exc.error}
        except Unreachable as exc:
            return 503, {"ok": False, "error": {"code": "unreachable", "message": str(exc)}}


def _warm_checker() -> None:
    """Import the language and the planner now, not when the first run's path is wanted (a
    cold import takes a second or more: the planned path would come after a short run)."""
    import runtime.controller.checker  # noqa: F401
    import runtime.motion.check  # noqa: F401
    import lang.render  # noqa: F401


async def _json_body(request: Request) -> dict | None:
    raw = await request.body()
    if len(raw) > MAX_BODY:
        return None
    try:
        body = json.loads(raw or b"{}")
    except ValueError:
        return None
    return body if isinstance(body, dict) else None


def _bad(message: str) -> JSONResponse:
    return JSONResponse({"ok": False, "error": {"code": "bad_request", "message": message}}, 400)


def build_app(panel: Panel) -> Starlette:
    async def index(request: Request) -> Response:
        return FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-cache"})

    async def plotly(request: Request) -> Response:
        path = plotly_js()
        if path is None:
            from plotly.offline import get_plotlyjs

            return Response(get_plotlyjs(), media_type="text/javascript")
        return FileResponse(path, media_type="text/javascript",
                            headers={"Cache-Control": "max-age=86400"})

    async def state(request: Request) -> Response:
        return JSONResponse(panel.model.delta({}))

    async def command(request: Request) -> Response:
        cmd = request.path_params["cmd"]
        if cmd not in COMMANDS:
            return _bad(f"unknown command `{cmd[:40]}`")
        body = await _json_body(request)
        if body is None:
            return _bad("the body must be a JSON object")
        code, reply = await panel.command(cmd, body)
        return JSONResponse(reply, code)

    async def check(request: Request) -> Response:
        body = await _json_body(request)
        if body is None or not isinstance(body.get("source"), str):
            return _bad("the body must be a JSON object with a string `source`")
        result = await asyncio.to_thread(check_script, panel.robot, body["source"],
                                         str(body.get("filename") or "panel.robot"))
        return JSONResponse(result)

    async def runs(request: Request) -> Response:
        try:
            reply = await panel.link.request("runs", limit=30)
        except Unreachable as exc:
            return JSONResponse({"ok": False, "error": {"code": "unreachable",
                                                        "message": str(exc)}}, 503)
        return JSONResponse({"ok": True, "runs": reply.get("runs", [])})

    async def one_run(request: Request) -> Response:
        try:
            run_id = int(request.path_params["run_id"])
            run = (await panel.link.request("runs", run_id=run_id))["run"]
            points = await run_figures(panel.robot, panel.address, run, f"{panel.name} history",
                                       panel.token)
        except Refused as exc:
            return JSONResponse({"ok": False, "error": exc.error}, 404)
        except (Unreachable, ValueError) as exc:
            return JSONResponse({"ok": False, "error": {"code": "unreachable",
                                                        "message": str(exc)}}, 503)
        path = None
        if run.get("source") and run.get("kind") == "program":
            path = await asyncio.to_thread(plan_path, panel.robot, run["source"],
                                           run.get("filename") or "<submitted>")
        return JSONResponse({"ok": True, "run": run, "points": points, "planned_path": path})

    async def updates(websocket: WebSocket) -> None:
        """One update in flight per page: the next is built when the page has acknowledged
        the last, from everything new by then. A slow page gets fewer, fuller updates,
        never a queue of stale ones (which would put its numbers seconds behind)."""
        await websocket.accept()
        model, version = panel.model, -1
        cursor: dict = {}
        acked = asyncio.Event()
        closed = asyncio.create_task(_acks(websocket, acked))
        try:
            while not closed.done():
                await model.wait_change(version, 1.0)
                version = model.version
                acked.clear()
                await websocket.send_text(json.dumps(model.delta(cursor), separators=(",", ":")))
                ack = asyncio.create_task(acked.wait())
                await asyncio.wait({ack, closed}, return_when=asyncio.FIRST_COMPLETED)
                ack.cancel()
                await asyncio.sleep(PUSH_INTERVAL_S)
        except (WebSocketDisconnect, RuntimeError, OSError):
            pass
        finally:
            closed.cancel()

    @contextlib.asynccontextmanager
    async def lifespan(app):
        await panel.start()
        yield
        await panel.stop()

    routes = [Route("/", index), Route("/vendor/plotly.min.js", plotly),
              Route("/api/state", state), Route("/api/command/{cmd}", command, methods=["POST"]),
              Route("/api/check", check, methods=["POST"]), Route("/api/runs", runs),
              Route("/api/runs/{run_id}", one_run), WebSocketRoute("/ws", updates),
              Mount("/static", StaticFiles(directory=STATIC), name="static")]
    return Starlette(routes=routes, lifespan=lifespan)


async def _acks(websocket: WebSocket, acked: asyncio.Event) -> None:
    """The page's acknowledgements, until it goes away."""
    with contextlib.suppress(WebSocketDisconnect, RuntimeError, OSError):
        while True:
            if await websocket.receive_text() == "ack":
                acked.set()


def serve(robot: RobotModel, controller: Address, sock, on_ready=None, token: str | None = None,
          guard=None) -> None:
    """Serve the panel on the bound socket `sock` until SIGINT/SIGTERM. `token` is the
    controller's; `guard` wraps the app (runtime/panel/guard.py: who may use the page)."""
    import uvicorn

    host, port = sock.getsockname()[:2]
    app = build_app(Panel(robot, controller, f"robolang panel {host}:{port}", token))
    config = uvicorn.Config(guard(app) if guard is not None else app, log_level="warning",
                            lifespan="on", ws="websockets-sansio", timeout_graceful_shutdown=2)
    server = uvicorn.Server(config)
    if on_ready is not None:
        on_ready()
    asyncio.run(server.serve(sockets=[sock]))
