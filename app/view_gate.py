"""A token gate in front of the 3D view, for binds other than loopback.

viser has no authentication. With a token, ``hri serve`` binds viser to 127.0.0.1 on a
port of its own and puts this gate on the address the user asked for: every HTTP request
and the WebSocket must carry the token, as ``?token=...`` in the URL (the link printed at
start) or as the cookie the gate sets on the first good request, so that the page's own
asset requests and its WebSocket pass too. Anything else gets 401 with a message saying
how to pass it. Authorised HTTP requests are fetched from viser; an authorised WebSocket
is piped to viser's, message for message, with the client's ``viser-v…`` subprotocol.

Runs its own asyncio loop in a thread (``websockets``, the library viser serves with).
"""

from __future__ import annotations

import asyncio
import hmac
import http
import threading
import urllib.error
import urllib.parse
import urllib.request
from http.cookies import SimpleCookie
from typing import Any

import websockets
from websockets.asyncio.client import connect
from websockets.asyncio.server import ServerConnection, serve
from websockets.datastructures import Headers
from websockets.http11 import Request, Response
from websockets.typing import Subprotocol

COOKIE = "hri_view_token"
HELP = (
    "This 3D view needs the token printed by `hri serve` at start: open the URL it printed, "
    "or add ?token=<token> to this address."
)
# headers passed from viser's answer to the browser
PASSED = ("Content-Type", "Content-Encoding", "Cache-Control", "Last-Modified", "ETag")


def _request_token(request: Request) -> tuple[str | None, bool]:
    """The token a request carries and whether it came in the URL (then set the cookie)."""
    query = urllib.parse.urlsplit(request.path).query
    from_query = urllib.parse.parse_qs(query).get("token")
    if from_query:
        return from_query[0], True
    cookie = SimpleCookie()
    try:
        cookie.load(request.headers.get("Cookie", ""))
    except Exception:  # a malformed Cookie header carries no token
        return None, False
    morsel = cookie.get(COOKIE)
    return (morsel.value if morsel is not None else None), False


def _deny() -> Response:
    body = (HELP + "\n").encode()
    headers = Headers(
        {
            "Content-Type": "text/plain; charset=utf-8",
            "Content-Length": str(len(body)),
            "WWW-Authenticate": 'Bearer realm="hri-intent 3D view"',
        }
    )
    return Response(http.HTTPStatus.UNAUTHORIZED, "Unauthorized", headers, body)


class ViewGate:
    """Serve ``host:port``; pass authorised traffic to viser at ``127.0.0.1:upstream``."""

    def __init__(self, host: str, port: int, upstream_port: int, token: str) -> None:
        if not token:
            raise ValueError("the view gate needs a non-empty token")
        self.host, self.port, self.upstream = host, port, upstream_port
        self._token = token.encode()
        self._loop = asyncio.new_event_loop()
        self._started = threading.Event()
        self._stop: asyncio.Future[None] | None = None
        self._error: BaseException | None = None
        self.denied = 0  # requests refused (no or wrong token)
        self._thread = threading.Thread(target=self._run, name="view-gate", daemon=True)

    # ------------------------------------------------------------------ lifecycle
    def start(self, timeout: float = 10.0) -> None:
        self._thread.start()
        if not self._started.wait(timeout) or self._error is not None:
            raise OSError(
                f"the 3D view gate could not serve {self.host}:{self.port}: {self._error}"
            )

    def stop(self) -> None:
        if self._stop is not None:
            self._loop.call_soon_threadsafe(self._stop.set_result, None)
        self._thread.join(5.0)

    def _run(self) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._loop.run_until_complete(self._serve())
        except BaseException as exc:  # reported by start()
            self._error = exc
            self._started.set()

    async def _serve(self) -> None:
        self._stop = self._loop.create_future()
        async with serve(
            self._pipe,
            self.host,
            self.port,
            process_request=self._gate,
            select_subprotocol=lambda _c, offered: next(
                (Subprotocol(p) for p in offered if p.startswith("viser-v")), None
            ),
            max_size=50 * 1024 * 1024,
            compression=None,
        ):
            self._started.set()
            await self._stop

    # ------------------------------------------------------------------ requests
    def _authorised(self, token: str | None) -> bool:
        return token is not None and hmac.compare_digest(token.encode(), self._token)

    async def _gate(self, connection: ServerConnection, request: Request) -> Response | None:
        token, from_query = _request_token(request)
        if not self._authorised(token):
            self.denied += 1
            return _deny()
        if request.headers.get("Upgrade", "").lower() == "websocket":
            return None  # handshake goes on; _pipe connects it to viser
        response = await asyncio.to_thread(self._fetch, request)
        if from_query:
            response.headers["Set-Cookie"] = f"{COOKIE}={token}; Path=/; HttpOnly; SameSite=Strict"
        return response

    def _fetch(self, request: Request) -> Response:
        path = urllib.parse.urlsplit(request.path).path or "/"
        req = urllib.request.Request(f"http://127.0.0.1:{self.upstream}{path}")
        enc = request.headers.get("Accept-Encoding")
        if enc:
            req.add_header("Accept-Encoding", enc)
        try:
            with urllib.request.urlopen(req, timeout=10) as up:
                status, headers, body = up.status, up.headers, up.read()
        except urllib.error.HTTPError as exc:
            status, headers, body = exc.code, exc.headers, exc.read()
        except OSError as exc:
            msg = f"the 3D view is not answering ({exc})\n".encode()
            return Response(
                http.HTTPStatus.BAD_GATEWAY,
                "Bad Gateway",
                Headers({"Content-Type": "text/plain", "Content-Length": str(len(msg))}),
                msg,
            )
        out = Headers({k: headers[k] for k in PASSED if headers.get(k)})
        out["Content-Length"] = str(len(body))
        return Response(status, http.HTTPStatus(status).phrase, out, body)

    async def _pipe(self, client: ServerConnection) -> None:
        proto = client.subprotocol
        try:
            async with connect(
                f"ws://127.0.0.1:{self.upstream}",
                subprotocols=[proto] if proto else None,
                max_size=50 * 1024 * 1024,
                compression=None,
                open_timeout=10,
            ) as upstream:
                await _both_ways(client, upstream)
        except (OSError, websockets.exceptions.WebSocketException):
            pass  # either side went away: the other is closed by the context managers


async def _both_ways(a: Any, b: Any) -> None:
    async def copy(src: Any, dst: Any) -> None:
        async for message in src:
            await dst.send(message)

    tasks = [asyncio.create_task(copy(a, b)), asyncio.create_task(copy(b, a))]
    done, pending = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    for t in pending:
        t.cancel()
    for t in done:
        if t.exception() is not None and not isinstance(
            t.exception(), websockets.exceptions.ConnectionClosed
        ):
            raise t.exception()  # type: ignore[misc]
