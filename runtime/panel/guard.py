"""Who may use the panel's page and API: an ASGI wrapper around the app.

The page can move the arm, so a browser must not be tricked into it. On loopback (the default)
only requests addressed to a loopback name are served (a DNS-rebinding page arrives with its
own host name), and a request that says it comes from another origin — a cross-site form or
fetch, a WebSocket opened by another site — is refused. Beyond loopback the panel needs a token
of its own (`--panel-token-file` / $ROBOLANG_PANEL_TOKEN): the first visit gives it as
`?token=...`, which is exchanged for a same-site, HTTP-only cookie; every later request,
WebSocket included, must carry that cookie. Tokens travel in clear text (plain HTTP): beyond a
trusted network, put the panel behind an encrypting proxy or tunnel.
"""

from __future__ import annotations

import hmac
from http.cookies import SimpleCookie
from urllib.parse import parse_qs, urlencode, urlsplit

COOKIE = "robolang_panel"
LOOPBACK_NAMES = frozenset({"127.0.0.1", "localhost", "::1"})
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})


def is_loopback(host: str) -> bool:
    import ipaddress

    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def _hostname(host: str) -> str:
    return (urlsplit(f"//{host}").hostname or "").lower()


class Guard:
    def __init__(self, app, token: str | None, loopback_only: bool) -> None:
        self.app, self.token, self.loopback_only = app, token, loopback_only

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        host = headers.get("host", "")
        origin = headers.get("origin")
        changes = scope["type"] == "websocket" or scope.get("method") not in SAFE_METHODS
        if self.loopback_only and _hostname(host) not in LOOPBACK_NAMES:
            await _deny(scope, receive, send, 403, f"this panel answers to loopback names only, "
                                                   f"not `{host[:80]}`")
            return
        if changes and origin is not None and urlsplit(origin).netloc != host:
            await _deny(scope, receive, send, 403, "a request from another site's page is "
                                                   "refused")
            return
        if self.token is not None:
            query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
            given = (query.get("token") or [""])[0]
            cookie = SimpleCookie(headers.get("cookie", ""))
            held = cookie[COOKIE].value if COOKIE in cookie else ""
            if given and self._matches(given) and scope["type"] == "http":
                await _set_cookie_and_redirect(scope, send, self.token, query)
                return
            if not (self._matches(held) or self._matches(given)):
                await _deny(scope, receive, send, 401, "this panel needs its token: open it as "
                                                       "http://HOST:PORT/?token=THE-PANEL-TOKEN")
                return
        await self.app(scope, receive, send)

    def _matches(self, given: str) -> bool:
        return self.token is not None and bool(given) and hmac.compare_digest(given.encode(),
                                                                        self.token.encode())


async def _deny(scope, receive, send, status: int, message: str) -> None:
    if scope["type"] == "websocket":
        await receive()  # websocket.connect
        await send({"type": "websocket.close", "code": 1008, "reason": message[:120]})
        return
    body = f"robolang panel: {message}\n".encode()
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"text/plain; charset=utf-8"),
                            (b"content-length", str(len(body)).encode())]})
    await send({"type": "http.response.body", "body": body})


async def _set_cookie_and_redirect(scope, send, token: str, query: dict) -> None:
    rest = {k: v for k, v in query.items() if k != "token"}
    location = scope.get("path", "/") + (f"?{urlencode(rest, doseq=True)}" if rest else "")
    cookie = f"{COOKIE}={token}; Path=/; HttpOnly; SameSite=Strict"
    await send({"type": "http.response.start", "status": 303,
                "headers": [(b"location", location.encode()), (b"set-cookie", cookie.encode()),
                            (b"content-length", b"0")]})
    await send({"type": "http.response.body", "body": b""})
