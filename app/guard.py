"""The API's front door: the token for every route (token mode), and a bound on the HTTP
requests in progress (issue #17).

- **Token.** With a token (``hri serve`` on an address other than loopback), every HTTP
  route wants it except :data:`OPEN_PATHS`: the liveness probe and the landing page with
  its stylesheet, which asks for the token. Recordings are a person's motion data, so
  reads are guarded as well as control. The token is accepted as
  ``Authorization: Bearer <token>``, as ``?token=<token>``, or as the cookie
  :data:`COOKIE` (the landing page sets it; the 3D view's gate, app.view_gate, sets the
  same one, cookies being per host whatever the port). The WebSocket route checks the
  token itself (it answers with a WebSocket denial).
- **Load.** At most ``max_in_flight`` HTTP requests are served at once; one more gets an
  immediate 503 with ``Retry-After``, instead of a queue that grows until every client
  times out. ``/api/health`` is exempt (monitoring must see a busy server as alive).
"""

from __future__ import annotations

import hmac
import json
from collections.abc import Awaitable, Callable, Mapping
from typing import Any

from starlette.requests import HTTPConnection

COOKIE = "hri_view_token"  # = app.view_gate.COOKIE (one token, one cookie per host)
OPEN_PATHS = frozenset({"/api/health", "/", "/static/style.css"})
MAX_IN_FLIGHT = 64  # HTTP requests served at once (the thread pool has 40 threads)
AUTH_HELP = (
    "this server needs the API token it was started with: send the header "
    "'Authorization: Bearer <token>' or add '?token=<token>' to the URL (a browser: "
    "enter it on the landing page)"
)

Scope = dict[str, Any]
Receive = Callable[[], Awaitable[dict[str, Any]]]
Send = Callable[[dict[str, Any]], Awaitable[None]]


def token_ok(
    token: str | None, headers: Mapping[str, str], query: Mapping[str, str], cookies: Any
) -> bool:
    """True if no token is needed or the request carries it (constant-time compare)."""
    if token is None:
        return True
    want = token.encode()
    candidates = []
    scheme, _, cred = headers.get("authorization", "").partition(" ")
    if scheme.lower() == "bearer" and cred.strip():
        candidates.append(cred.strip())
    if query.get("token"):
        candidates.append(query["token"])
    if cookies and cookies.get(COOKIE):
        candidates.append(cookies[COOKIE])
    return any(hmac.compare_digest(c.encode(), want) for c in candidates)


async def _json(send: Send, status: int, detail: str, headers: list[tuple[bytes, bytes]]) -> None:
    body = json.dumps({"detail": detail}).encode()
    head = [
        (b"content-type", b"application/json"),
        (b"content-length", str(len(body)).encode()),
        *headers,
    ]
    await send({"type": "http.response.start", "status": status, "headers": head})
    await send({"type": "http.response.body", "body": body})


class Guard:
    """ASGI middleware (see the module docstring). ``stats`` counts what it refused."""

    def __init__(
        self,
        app: Any,
        token: str | None,
        max_in_flight: int = MAX_IN_FLIGHT,
        stats: dict[str, int] | None = None,
    ) -> None:
        self.app = app
        self.token = token
        self.max_in_flight = max_in_flight
        self.in_flight = 0
        self.stats = {} if stats is None else stats  # shared with /api/health
        for k in ("http_in_flight", "http_max_in_flight", "http_refused_busy", "refused_token"):
            self.stats.setdefault(k, 0)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        path = scope.get("path", "")
        if self.token is not None and path not in OPEN_PATHS:
            conn = HTTPConnection(scope)
            if not token_ok(self.token, conn.headers, conn.query_params, conn.cookies):
                self.stats["refused_token"] += 1
                await _json(send, 401, AUTH_HELP, [(b"www-authenticate", b"Bearer")])
                return
        if path == "/api/health":
            await self.app(scope, receive, send)
            return
        if self.in_flight >= self.max_in_flight:
            self.stats["http_refused_busy"] += 1
            msg = (
                f"server busy: {self.in_flight} requests in progress (limit "
                f"{self.max_in_flight}); retry in a moment"
            )
            await _json(send, 503, msg, [(b"retry-after", b"1")])
            return
        self.in_flight += 1
        st = self.stats
        st["http_in_flight"] = self.in_flight
        st["http_max_in_flight"] = max(st["http_max_in_flight"], self.in_flight)
        try:
            await self.app(scope, receive, send)
        finally:
            self.in_flight -= 1
            st["http_in_flight"] = self.in_flight
