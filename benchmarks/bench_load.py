"""Load on the live API (issue #17): N WebSocket telemetry subscribers and REST clients
polling ``GET /api/state`` and sending ``PUT /api/handle``, against a real ``hri serve``
(two processes, Panda) on loopback. Bounded: each run lasts ``--seconds`` and sends at
most ``rate x seconds`` requests.

    .venv/bin/python benchmarks/bench_load.py --subscribers 1 10 50 --rate 50 200 --seconds 30
    .venv/bin/python benchmarks/bench_load.py --subscribers 50 --rate 200 --seconds 300

Per run it reports: the physics' late ticks (> 5 ms after their slot) and simulated/wall
time; p50/p99 latency of /api/state and /api/handle and the rate served; HTTP statuses
(5xx, 503); WebSocket messages received per subscriber and dropped (gaps in ``seq``:
the server down-samples a subscriber that falls behind); the resident memory of both
processes at the start and end of the run and its slope over the run (flat?); the CPU
each process used. ``--stalled K`` adds K subscribers that never read (the server must
drop them, not buffer for them). Prints a table and one JSON line per run; timing is
measured here, never asserted in tests (tests/test_load.py asserts behaviour only).

The load generator runs on the same cores as the server (one asyncio process, httpx and
websockets); its CPU is reported too.
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import contextlib
import json
import math
import os
import re
import socket
import subprocess
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
CLIENT_HZ = 10.0  # [req/s] per REST client: 5 GET /api/state + 5 PUT /api/handle
WS_HZ = 20.0  # [messages/s] asked by each subscriber (the server's default)
SEQ = re.compile(r'"seq":(\d+)\}$')


def arun(coro: Any) -> Any:
    """``asyncio.run(coro)`` in a thread of its own, so that it works even where the
    calling thread already runs an event loop (pytest after Playwright's sync API)."""
    import threading

    box: dict[str, Any] = {}

    def target() -> None:
        try:
            box["value"] = asyncio.run(coro)
        except BaseException as exc:  # re-raised in the caller
            box["error"] = exc

    t = threading.Thread(target=target, name="bench-load-loop")
    t.start()
    t.join()
    if "error" in box:
        raise box["error"]
    return box.get("value")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def rss_mib(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return math.nan


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def percentile(values: list[float], q: float) -> float:
    if not values:
        return math.nan
    v = sorted(values)
    return v[min(len(v) - 1, int(q * len(v)))]


def slope_per_min(samples: list[tuple[float, float]]) -> float:
    """Least-squares slope [MiB/min] of (t [s], MiB) samples."""
    if len(samples) < 3:
        return math.nan
    n = len(samples)
    mt = sum(t for t, _ in samples) / n
    mv = sum(v for _, v in samples) / n
    den = sum((t - mt) ** 2 for t, _ in samples)
    return 60.0 * sum((t - mt) * (v - mv) for t, v in samples) / den if den else math.nan


# ------------------------------------------------------------------------------ server
class Server:
    """``hri serve`` (Panda, physics in its own process) on loopback ports, in a fresh
    working directory; stopped with SIGTERM by its pid."""

    def __init__(self, extra: list[str] | None = None) -> None:
        self.api = free_port()
        self.workdir = tempfile.TemporaryDirectory(prefix="bench-load-")
        cmd = [sys.executable, "-m", "app.cli", "serve", "--port", str(free_port())]
        self.proc = subprocess.Popen(
            [*cmd, "--api-port", str(self.api), *(extra or [])],
            cwd=self.workdir.name,
            env=dict(os.environ, PYTHONPATH=str(REPO)),
            stdout=subprocess.DEVNULL,
        )
        self.base = f"http://127.0.0.1:{self.api}"

    def wait(self, timeout: float = 180.0) -> dict[str, Any]:
        import httpx

        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"hri serve exited with {self.proc.returncode}")
            try:
                r = httpx.get(f"{self.base}/api/health", timeout=2)
                if r.status_code == 200 and (r.json().get("realtime") or {}).get("alive"):
                    return dict(r.json())
            except httpx.HTTPError:
                pass
            time.sleep(0.2)
        raise RuntimeError("hri serve did not answer")

    def stop(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(5)
        self.workdir.cleanup()


# ------------------------------------------------------------------------------ load
@dataclass
class Tally:
    lat: dict[str, list[float]] = field(
        default_factory=lambda: {"state": [], "handle": [], "health": []}
    )
    status: Counter[int] = field(default_factory=Counter)
    errors: Counter[str] = field(default_factory=Counter)  # transport errors by type
    ws_received: list[int] = field(default_factory=list)
    ws_dropped: list[int] = field(default_factory=list)
    ws_closed_early: int = 0
    ws_close_codes: Counter[str] = field(default_factory=Counter)  # of the early closes
    ws_refused: int = 0


async def rest_client(base: str, i: int, rate: float, end: float, tally: Tally) -> None:
    """One client: alternately GET /api/state and PUT /api/handle at ``rate`` req/s
    (a fixed schedule; a slow answer delays this client's next request)."""
    import httpx

    period = 1.0 / rate
    home: list[float] | None = None
    loop = asyncio.get_running_loop()
    nxt = loop.time() + (i % 20) * period / 20  # spread the clients' phases
    k = 0
    async with httpx.AsyncClient(base_url=base, timeout=10.0) as c:
        while (now := loop.time()) < end:
            if now < nxt:
                await asyncio.sleep(nxt - now)
            nxt += period
            kind = "state" if (k % 2 == 0 or home is None) else "handle"
            k += 1
            t0 = time.perf_counter()
            try:
                if kind == "state":
                    r = await c.get("/api/state")
                    if r.status_code == 200 and home is None:
                        home = r.json()["home"]
                else:
                    assert home is not None
                    y = home[1] + 0.1 * math.sin(0.5 * time.monotonic() + i)
                    r = await c.put("/api/handle", json={"x_Hd": [home[0], y, home[2]]})
            except httpx.HTTPError as exc:
                tally.errors[type(exc).__name__] += 1
                continue
            tally.lat[kind].append(time.perf_counter() - t0)
            tally.status[r.status_code] += 1


async def health_probe(base: str, end: float, tally: Tally) -> None:
    """GET /api/health twice a second: the latency of the cheapest route, a baseline
    that shows how much of /api/state's is the machine's (CPU contention) rather than
    the route's own."""
    import httpx

    loop = asyncio.get_running_loop()
    async with httpx.AsyncClient(base_url=base, timeout=10.0) as c:
        while loop.time() < end:
            t0 = time.perf_counter()
            try:
                r = await c.get("/api/health")
            except httpx.HTTPError as exc:
                tally.errors[type(exc).__name__] += 1
            else:
                tally.lat["health"].append(time.perf_counter() - t0)
                tally.status[r.status_code] += 1
            await asyncio.sleep(0.5)


async def subscriber(base: str, end: float, tally: Tally) -> None:
    from websockets.asyncio.client import connect
    from websockets.exceptions import ConnectionClosed, InvalidStatus

    url = base.replace("http://", "ws://") + f"/ws/telemetry?hz={WS_HZ:g}"
    got, first, last = 0, None, None
    try:
        async with connect(url, max_size=2**22, open_timeout=20) as ws:
            while (left := end - asyncio.get_running_loop().time()) > 0:
                try:
                    msg = await asyncio.wait_for(ws.recv(), left)
                except TimeoutError:
                    break
                m = SEQ.search(msg if isinstance(msg, str) else msg.decode())
                if m:
                    seq = int(m.group(1))
                    first = seq if first is None else first
                    last = seq
                got += 1
    except InvalidStatus:
        tally.ws_refused += 1
        return
    except ConnectionClosed as exc:
        tally.ws_closed_early += 1
        who = "by server" if exc.rcvd is not None else "by client"
        code = exc.rcvd.code if exc.rcvd is not None else (exc.sent.code if exc.sent else None)
        reason = (exc.rcvd or exc.sent).reason if (exc.rcvd or exc.sent) else ""
        tally.ws_close_codes[f"{code} {who} {reason}".strip()] += 1
    except OSError as exc:
        tally.ws_closed_early += 1
        tally.ws_close_codes[type(exc).__name__] += 1
    tally.ws_received.append(got)
    tally.ws_dropped.append(0 if first is None or last is None else last - first + 1 - got)


def stalled_subscriber(api: int) -> socket.socket:
    """A WebSocket client that completes the handshake and then never reads (a frozen
    browser tab): a tiny receive buffer, so the server's sends back up within seconds."""
    s = socket.socket()
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    s.connect(("127.0.0.1", api))
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall(
        (
            f"GET /ws/telemetry?hz=60 HTTP/1.1\r\nHost: 127.0.0.1:{api}\r\n"
            "Upgrade: websocket\r\nConnection: Upgrade\r\n"
            f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
        ).encode()
    )
    return s


async def _load(base: str, subscribers: int, rate: float, seconds: float, tally: Tally) -> None:
    loop = asyncio.get_running_loop()
    end = loop.time() + seconds
    n_rest = max(1, round(rate / CLIENT_HZ)) if rate > 0 else 0
    per = rate / n_rest if n_rest else 0.0
    tasks = [asyncio.create_task(subscriber(base, end, tally)) for _ in range(subscribers)]
    tasks += [asyncio.create_task(rest_client(base, i, per, end, tally)) for i in range(n_rest)]
    tasks.append(asyncio.create_task(health_probe(base, end, tally)))
    await asyncio.gather(*tasks)


def run(
    subscribers: int,
    rate: float,
    seconds: float,
    stalled: int = 0,
    server: Server | None = None,
    warmup: float = 20.0,
    stalled_wait: float = 0.0,
) -> dict[str, Any]:
    """One load run against ``server`` (started here if None), after ``warmup`` seconds
    (the API process fills its 15 s chart histories first). Returns the figures.

    ``stalled_wait`` [s]: after the run, keep the stalled subscribers open up to this
    long until the server has dropped them all. The server drops one once its sends
    block for 2 s, which happens only after the kernel's send buffer for that socket
    is full (it grows, tcp_wmem); on a loaded machine the stream is slower and that
    took longer than a 20 s run once (a fresh-clone suite, December 2026)."""
    import httpx

    own = server is None
    srv = server or Server()
    try:
        h0 = srv.wait()
        pids = {"api": srv.proc.pid, "physics": int(h0["realtime"]["pid"])}
        time.sleep(warmup)
        stalled_socks = [stalled_subscriber(srv.api) for _ in range(stalled)]
        h0 = httpx.get(f"{srv.base}/api/health", timeout=10).json()
        cpu0 = {k: cpu_seconds(p) for k, p in pids.items()}
        me0 = time.process_time()
        mem: dict[str, list[tuple[float, float]]] = {k: [] for k in pids}
        tally = Tally()
        wall0 = time.perf_counter()

        async def main() -> None:
            async def sample() -> None:
                while True:
                    for k, p in pids.items():
                        mem[k].append((time.perf_counter() - wall0, rss_mib(p)))
                    await asyncio.sleep(1.0)

            sampler = asyncio.create_task(sample())
            try:
                await _load(srv.base, subscribers, rate, seconds, tally)
            finally:
                sampler.cancel()

        arun(main())
        wall = time.perf_counter() - wall0
        h1 = httpx.get(f"{srv.base}/api/health", timeout=10).json()
        cpu = {k: (cpu_seconds(p) - cpu0[k]) / wall for k, p in pids.items()}
        deadline = time.monotonic() + stalled_wait
        while stalled and h1["server"]["ws_dropped_slow"] < stalled:
            if time.monotonic() > deadline:
                break
            time.sleep(0.5)
            h1["server"] = httpx.get(f"{srv.base}/api/health", timeout=10).json()["server"]
        for s in stalled_socks:
            s.close()
        r0, r1 = h0["realtime"], h1["realtime"]
        ticks = r1["ticks"] - r0["ticks"]
        late = r1["late_ticks"] - r0["late_ticks"]
        # the physics' own wall clock between the two reads (its last tick's time)
        span = r1["heartbeat_s"] - r0["heartbeat_s"]
        served = sum(tally.status.values())
        out = {
            "subscribers": subscribers,
            "rate_aimed": rate,
            "stalled": stalled,
            "seconds": round(wall, 1),
            "ticks": ticks,
            "late_fraction": late / ticks if ticks else math.nan,
            "sim_over_wall": ticks * 1e-3 / span if span > 0 else math.nan,
            "resyncs": r1["resyncs"] - r0["resyncs"],
            "physics_restarts": r1["restarts"],
            "rate_served": served / wall,
            "state_p50_ms": 1e3 * percentile(tally.lat["state"], 0.5),
            "state_p99_ms": 1e3 * percentile(tally.lat["state"], 0.99),
            "handle_p50_ms": 1e3 * percentile(tally.lat["handle"], 0.5),
            "handle_p99_ms": 1e3 * percentile(tally.lat["handle"], 0.99),
            "health_p50_ms": 1e3 * percentile(tally.lat["health"], 0.5),
            "health_p99_ms": 1e3 * percentile(tally.lat["health"], 0.99),
            "load_average_1min": os.getloadavg()[0],
            "status": dict(sorted(tally.status.items())),
            "http_5xx": sum(n for c, n in tally.status.items() if c >= 500),
            "http_503": tally.status.get(503, 0),
            "transport_errors": dict(tally.errors),
            "ws_received_min": min(tally.ws_received, default=0),
            "ws_msgs_per_sub_s": (
                sum(tally.ws_received) / len(tally.ws_received) / wall if tally.ws_received else 0.0
            ),
            "ws_dropped": sum(tally.ws_dropped),
            "ws_closed_early": tally.ws_closed_early,
            "ws_close_codes": dict(tally.ws_close_codes),
            "ws_refused": tally.ws_refused,
            "server": h1.get("server"),
            "rss_mib": {
                k: {
                    "start": v[0][1] if v else math.nan,
                    "end": v[-1][1] if v else math.nan,
                    "slope_per_min": slope_per_min(v[len(v) // 5 :]),
                }
                for k, v in mem.items()
            },
            "cpu_cores": {**cpu, "load_generator": (time.process_time() - me0) / wall},
            "physics_alive": bool(r1["alive"]),
        }
        return out
    finally:
        if own:
            srv.stop()


def service_times(n: int = 300) -> dict[str, dict[str, float]]:
    """The routes' own cost, without the network and the other clients: ``n``
    sequential requests per route through the ASGI app in this process, over a live
    Panda session in its own physics process. Per route: p50 latency and CPU time of
    this process per request [ms]."""
    import httpx

    from app.api import create_api
    from app.session_process import SessionProcess

    with tempfile.TemporaryDirectory() as tmp:
        session = SessionProcess("panda", recordings_dir=Path(tmp))
        try:
            session.wait_ready()
            app = create_api(session, stats=session.stats)
            home = session.home.tolist()

            async def measure() -> dict[str, dict[str, float]]:
                out = {}
                transport = httpx.ASGITransport(app=app)
                async with httpx.AsyncClient(transport=transport, base_url="http://t") as c:
                    calls = {
                        "state": lambda: c.get("/api/state"),
                        "health": lambda: c.get("/api/health"),
                        "handle": lambda: c.put("/api/handle", json={"x_Hd": home}),
                    }
                    await calls["state"]()  # the first builds the metrics
                    for name, call in calls.items():
                        lat = []
                        cpu0 = time.process_time()
                        for _ in range(n):
                            t0 = time.perf_counter()
                            r = await call()
                            lat.append(time.perf_counter() - t0)
                            assert r.status_code == 200, r.text
                            await asyncio.sleep(0.005)  # ~realistic spacing
                        out[name] = {
                            "p50_ms": 1e3 * percentile(lat, 0.5),
                            "cpu_ms_per_request": 1e3 * (time.process_time() - cpu0) / n,
                        }
                return out

            return arun(measure())
        finally:
            session.stop()


HEAD = (
    f"{'subs':>4} {'req/s':>6} {'served':>6} {'late%':>6} {'sim/wall':>8} "
    f"{'state p50':>9} {'p99':>6} {'handle p50':>10} {'p99':>6} {'5xx':>4} {'503':>4} "
    f"{'ws msg/s':>8} {'ws drop':>7} {'RSS api MiB':>15} {'RSS phys MiB':>15} "
    f"{'cpu api':>7} {'phys':>5} {'gen':>5} {'health p50/p99':>14} {'load':>5}"
)


def row(r: dict[str, Any]) -> str:
    m = r["rss_mib"]

    def mem(k: str) -> str:
        return f"{m[k]['start']:.0f}->{m[k]['end']:.0f} ({m[k]['slope_per_min']:+.1f}/m)"

    c = r["cpu_cores"]
    return (
        f"{r['subscribers']:>4} {r['rate_aimed']:>6.0f} {r['rate_served']:>6.1f} "
        f"{100 * r['late_fraction']:>6.3f} {r['sim_over_wall']:>8.4f} "
        f"{r['state_p50_ms']:>9.1f} {r['state_p99_ms']:>6.1f} {r['handle_p50_ms']:>10.1f} "
        f"{r['handle_p99_ms']:>6.1f} {r['http_5xx']:>4} {r['http_503']:>4} "
        f"{r['ws_msgs_per_sub_s']:>8.1f} {r['ws_dropped']:>7} {mem('api'):>15} "
        f"{mem('physics'):>15} {c['api']:>7.2f} {c['physics']:>5.2f} {c['load_generator']:>5.2f} "
        f"{r['health_p50_ms']:>6.1f}/{r['health_p99_ms']:<7.1f} {r['load_average_1min']:>5.1f}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--subscribers", type=int, nargs="+", default=[1, 10, 50])
    ap.add_argument("--rate", type=float, nargs="+", default=[50.0, 200.0])
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--stalled", type=int, default=0, help="subscribers that never read")
    ap.add_argument(
        "--service", action="store_true", help="only the routes' own cost (in-process ASGI)"
    )
    args = ap.parse_args()
    if args.service:
        res = service_times()
        for name, v in res.items():
            print(
                f"{name:>7}: p50 {v['p50_ms']:.2f} ms, CPU {v['cpu_ms_per_request']:.2f} ms"
                " per request (this process; includes the client's share)"
            )
        print(json.dumps(res))
        return
    for n in args.subscribers:
        if not 0 <= n <= 50:
            ap.error("--subscribers: 0..50")
    for r in args.rate:
        if not 0 <= r <= 200:
            ap.error("--rate: 0..200 requests/s in all")
    if not 1 <= args.seconds <= 600:
        ap.error("--seconds: 1..600")
    # the server runs at nice -10 where allowed (app.server); so does the load generator,
    # or on a busy machine it measures its own starvation rather than the server
    with contextlib.suppress(PermissionError, OSError):
        os.setpriority(os.PRIO_PROCESS, 0, -10)
    srv = Server()
    try:
        print(HEAD, flush=True)
        results = []
        for n in args.subscribers:
            for rate in args.rate:
                r = run(n, rate, args.seconds, args.stalled, server=srv)
                results.append(r)
                print(row(r), flush=True)
        for r in results:
            print(json.dumps(r))
    finally:
        srv.stop()


if __name__ == "__main__":
    main()
