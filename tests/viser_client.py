"""A headless viser client for tests and benchmarks: connects with viser's subprotocol,
reports a camera (viser counts a connection as a client only after that, as a browser
does), sends raw client messages, and drains everything the server sends. It loads the
server as a browser would, without rendering anything."""

from __future__ import annotations

import asyncio
import threading
from typing import Any

import msgspec
import viser
from websockets.asyncio.client import connect

CAMERA: dict[str, Any] = {
    "type": "ViewerCameraMessage",
    "wxyz": [1.0, 0.0, 0.0, 0.0],
    "position": [1.0, 1.0, 1.0],
    "fov": 1.0,
    "near": 0.01,
    "far": 100.0,
    "image_height": 600,
    "image_width": 800,
    "look_at": [0.0, 0.0, 0.0],
    "up_direction": [0.0, 0.0, 1.0],
}


def encode(message: dict[str, Any]) -> bytes:
    return msgspec.msgpack.encode(message)


class ViserClient:
    """Runs in a thread of its own until :meth:`close`. ``received`` counts frames,
    ``bytes`` their size."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.received = 0
        self.bytes = 0
        self._loop = asyncio.new_event_loop()
        self._ws: Any = None
        self._open = threading.Event()
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        if not self._open.wait(10.0):
            raise RuntimeError(f"could not connect to {url}")

    def _run(self) -> None:
        asyncio.set_event_loop(self._loop)
        self._loop.run_until_complete(self._main())

    async def _main(self) -> None:
        proto = f"viser-v{viser.__version__}"
        async with connect(self.url, subprotocols=[proto], max_size=None) as ws:
            self._ws = ws
            await ws.send(encode(CAMERA))
            self._open.set()
            try:
                async for frame in ws:
                    self.received += 1
                    self.bytes += len(frame)
            except Exception:
                pass
        self._done.set()

    def send(self, message: dict[str, Any]) -> None:
        fut = asyncio.run_coroutine_threadsafe(self._ws.send(encode(message)), self._loop)
        fut.result(5.0)

    def close(self) -> None:
        if self._ws is not None and not self._done.is_set():
            fut = asyncio.run_coroutine_threadsafe(self._ws.close(), self._loop)
            try:
                fut.result(5.0)
            except Exception:
                pass
        self._thread.join(5.0)
