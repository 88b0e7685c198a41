"""The panel's link to the controller: asyncio, newline-delimited JSON (docs/protocol.md).

`ControllerLink.run` connects, names itself, subscribes and hands every event to a callback;
when the link is lost (the controller restarted, or is unreachable) it retries for ever and
resubscribes from the last sequence number seen + 1, so the log fills the gap. Requests fail
fast with `Unreachable` while the link is down instead of queueing.

With a token the link sends `auth` first when the controller's greeting says it wants one
(docs/protocol.md, "Who may move the arm"); `access` then says what the panel may do, so the
page can show a read-only panel as read-only instead of letting commands fail one by one.
"""

from __future__ import annotations

import asyncio
import itertools
import json
from dataclasses import dataclass
from typing import Awaitable, Callable

from runtime.controller.protocol import MAX_FRAME, encode

DEAD_AFTER = 3  # heartbeats of silence that mean a lost link (as the controller counts)
RETRY_S = (0.2, 0.5, 1.0, 2.0)  # reconnect delays, the last repeated


class Unreachable(Exception):
    """No link to the controller right now."""


class Refused(Exception):
    """The controller answered `ok: false`."""

    def __init__(self, error: dict) -> None:
        super().__init__(error.get("message", "request failed"))
        self.error = error


@dataclass(frozen=True)
class Address:
    host: str
    port: int

    def __str__(self) -> str:
        return f"{self.host}:{self.port}"


def parse_address(text: str, default_port: int = 7421) -> Address:
    """HOST:PORT, HOST or :PORT; ValueError with a message that says what is wrong."""
    host, sep, port = text.rpartition(":")
    if not sep:
        host, port = text, str(default_port)
    host = host.strip("[]") or "127.0.0.1"
    if not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"`{text}` is not HOST:PORT (port 1..65535)")
    return Address(host, int(port))


@dataclass(frozen=True)
class Access:
    """What this panel may do on the controller, and the words the page shows for it."""

    control: bool  # may send state-changing commands
    watch: bool  # may subscribe and read history
    text: str

    def to_json(self) -> dict:
        return {"control": self.control, "watch": self.watch, "text": self.text}


HOW_TO_GIVE = "start `robolang panel` with --token-file FILE or $ROBOLANG_CONTROLLER_TOKEN"


def access_for(mode: str, role: str | None, token_given: bool, rejected: bool) -> Access:
    """From the greeting's `auth` mode and the role `auth` answered (None: not sent)."""
    if mode == "none":
        return Access(True, True, "control (the controller needs no token)")
    if role == "control":
        return Access(True, True, "control (token accepted)")
    watch = mode != "control+read" or role == "read"
    if rejected:
        why = "the controller rejected the token"
    elif role == "read":
        why = "the token given is the read-only one"
    else:
        why = "no token"
    if not watch:
        return Access(False, False, f"no access: {why}; this controller needs a token even to "
                                    f"watch ({HOW_TO_GIVE})")
    return Access(False, True, f"read-only: {why} ({HOW_TO_GIVE} to send commands)")


async def open_link(address: Address, name: str, timeout: float = 3.0):
    """Connect and read the greeting: (reader, writer, hello)."""
    try:
        reader, writer = await asyncio.wait_for(
            asyncio.open_connection(address.host, address.port, limit=MAX_FRAME + 2), timeout)
    except (OSError, asyncio.TimeoutError) as exc:
        raise Unreachable(f"cannot connect to the controller at {address}: "
                          f"{getattr(exc, 'strerror', None) or exc or 'timed out'}") from None
    try:
        line = await asyncio.wait_for(reader.readline(), timeout)
        hello = json.loads(line)
    except (OSError, ValueError, asyncio.TimeoutError) as exc:
        writer.close()
        raise Unreachable(f"no greeting from the controller at {address}: {exc}") from None
    writer.write(encode({"cmd": "hello", "client": name}))
    return reader, writer, hello


class ControllerLink:
    def __init__(self, address: Address, name: str,
                 on_event: Callable[[dict], None],
                 on_link: Callable[[bool, dict | None, str, Access], None],
                 on_connected: Callable[["ControllerLink", dict], Awaitable[int | None]],
                 token: str | None = None) -> None:
        self.address, self.name, self.token = address, name, token
        self.token_rejected = False  # the controller said no once: not offered again
        self.access = access_for("none", None, token is not None, False)
        self._on_event, self._on_link, self._on_connected = on_event, on_link, on_connected
        self._ids = itertools.count(1)
        self._pending: dict[int, asyncio.Future] = {}
        self._writer: asyncio.StreamWriter | None = None
        self.hello: dict | None = None
        self.up = False
        self._closing = False

    async def request(self, cmd: str, timeout: float = 10.0, **fields) -> dict:
        if not self.up or self._writer is None:
            raise Unreachable(f"the controller at {self.address} is unreachable")
        rid = next(self._ids)
        future = asyncio.get_running_loop().create_future()
        self._pending[rid] = future
        try:
            self._writer.write(encode({"id": rid, "cmd": cmd, **fields}))
            reply = await asyncio.wait_for(future, timeout)
        except asyncio.TimeoutError:
            raise Unreachable(f"no answer to `{cmd}` within {timeout:g} s") from None
        finally:
            self._pending.pop(rid, None)
        if not reply.get("ok"):
            raise Refused(reply.get("error") or {})
        return reply

    async def run(self) -> None:
        """Connect, follow, reconnect: until `close`."""
        attempt = 0
        while not self._closing:
            try:
                reader, writer, hello = await open_link(self.address, self.name)
            except Unreachable as exc:
                self._on_link(False, None, str(exc), self.access)
                await asyncio.sleep(RETRY_S[min(attempt, len(RETRY_S) - 1)])
                attempt += 1
                continue
            attempt = 0
            reason = await self._follow(reader, writer, hello)
            self._on_link(False, None, reason, self.access)

    async def _follow(self, reader, writer, hello) -> str:
        self._writer, self.hello, self.up = writer, hello, True
        heartbeat = float(hello.get("heartbeat_s", 1.0))
        pinger = asyncio.create_task(self._ping(writer, heartbeat))
        reading = asyncio.create_task(self._read(reader, heartbeat))
        reason = "the controller closed the connection"
        try:
            await self._authenticate(hello)
            self._on_link(True, hello, "", self.access)
            if not self.access.watch:
                await reading  # nothing to follow: stay linked, show why
                return "the controller closed the connection"
            from_seq = await self._on_connected(self, hello)
            since = {} if from_seq is None else {"from_seq": from_seq}  # absent: live from now
            await self.request("subscribe", telemetry=True, every=1, **since)
            reason = await reading
        except (Unreachable, Refused, OSError) as exc:
            reason = reading.result() if reading.done() and not reading.cancelled() else str(exc)
        finally:
            self.up = False
            for task in (pinger, reading):
                task.cancel()
            writer.close()
            self._writer = None
        return reason

    async def _authenticate(self, hello: dict) -> None:
        mode, role = str(hello.get("auth", "none")), None
        if mode != "none" and self.token is not None and not self.token_rejected:
            try:
                role = (await self.request("auth", timeout=5.0, token=self.token)).get("role")
            except Refused:  # a wrong token: the controller closes this link; the next one
                self.token_rejected = True  # follows read-only rather than knocking again
                self.access = access_for(mode, None, True, True)
                raise Unreachable("the controller rejected the panel's token") from None
        self.access = access_for(mode, role, self.token is not None, self.token_rejected)

    async def _read(self, reader: asyncio.StreamReader, heartbeat: float) -> str:
        reason = await self._read_frames(reader, heartbeat)
        self.up = False
        for future in self._pending.values():  # a request waiting on a dead link fails now
            if not future.done():
                future.set_exception(Unreachable(f"link to {self.address} lost ({reason})"))
        return reason

    async def _read_frames(self, reader: asyncio.StreamReader, heartbeat: float) -> str:
        while True:
            try:
                line = await asyncio.wait_for(reader.readline(), heartbeat * DEAD_AFTER + 0.5)
            except asyncio.TimeoutError:
                return "the controller went silent"
            except (OSError, ValueError) as exc:  # ValueError: a frame over the limit
                return f"receive failed: {exc}"
            if not line:
                return "the controller closed the connection"
            try:
                message = json.loads(line)
            except ValueError:
                continue
            if "ok" in message:
                future = self._pending.get(message.get("id"))
                if future is not None and not future.done():
                    future.set_result(message)
            elif "event" in message:
                self._on_event(message)

    async def _ping(self, writer: asyncio.StreamWriter, heartbeat: float) -> None:
        while True:
            await asyncio.sleep(heartbeat)
            writer.write(encode({"cmd": "ping"}))

    def close(self) -> None:
        """Stop following (a bound run stays bound: its loss applies the policy)."""
        self._closing = True
        if self._writer is not None:
            self._writer.close()

    async def release_and_close(self) -> None:
        """Stop following; a run bound to this link is released first (stopping the panel
        must not apply the link-loss policy to the operator's program)."""
        self._closing = True
        if self.up:
            try:
                await self.request("release", timeout=2.0)
            except (Unreachable, Refused):
                pass
        if self._writer is not None:
            self._writer.close()
