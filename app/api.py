"""The REST + WebSocket API of the live demo, and the landing page.

A thin layer over :class:`app.session.LiveSession`: every handler validates its input,
calls one session method and returns plain JSON. Nothing here touches the lanes or the
controllers directly (docs/design.md, "Telemetry": everything downstream reads it).

Rules the handlers keep:

* Every bad value is a 4xx with a message that names the field (422 for a value, 404 for
  an unknown name, 409 for a wrong order of calls, 401 for a missing token); the running
  state is unchanged. A :class:`~hri_core.errors.ConfigError` from the session is a 422.
* Every number in every JSON answer is finite or ``null`` (NaN/inf never reach a client;
  a strict JSON parser would reject them).
* With ``token`` set, every route but ``/api/health`` and the landing page needs it
  (:mod:`app.guard`), as the header ``Authorization: Bearer <token>``, the query
  ``?token=<token>`` or the cookie the landing page sets. The token is compared in
  constant time, never echoed, and redacted from uvicorn's log lines.
* Blocking session calls run in the thread pool (sync handlers, ``run_in_threadpool`` in
  the WebSocket), so the event loop never waits on the session lock.
* Under load (:mod:`app.snapshot`, :mod:`app.guard`): the state document is built once
  and shared by every reader; a WebSocket subscriber that cannot keep up is down-sampled
  (its ``seq`` skips the messages it missed) and dropped when one send blocks for
  ``WS_SEND_TIMEOUT_S``; beyond ``max_subscribers`` WebSockets or ``max_in_flight`` HTTP
  requests the answer is a 503 saying so. The physics runs in its own process and never
  waits for any of this.
"""

from __future__ import annotations

import asyncio
import html
import json
import logging
import math
import re
import threading
import tomllib
from collections.abc import Callable, Mapping
from contextlib import suppress
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from fastapi import Depends, FastAPI, HTTPException, Request, WebSocket
from fastapi.exceptions import RequestValidationError
from fastapi.responses import (
    FileResponse,
    HTMLResponse,
    JSONResponse,
    RedirectResponse,
    Response,
)
from fastapi.security import APIKeyQuery, HTTPAuthorizationCredentials, HTTPBearer
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel, ConfigDict, Field
from starlette.concurrency import run_in_threadpool
from starlette.websockets import WebSocketDisconnect, WebSocketState

from hri_core.errors import ConfigError
from hri_core.resources import shipped_dir
from hri_core.run import axis_names

from .api_docs import install_offline_docs
from .guard import AUTH_HELP, COOKIE, MAX_IN_FLIGHT, Guard, token_ok
from .live_params import LiveParams, ParamsUpdate
from .live_protocol import LiveSessionLike, PlayStarted, StatsSnapshot
from .live_reader import HandleBusy
from .recording_store import list_recordings
from .snapshot import LATEST_MAX_AGE_S, METRICS_MAX_AGE_S, StateSnapshots

STATIC_DIR = shipped_dir("static")  # static/ of the checkout, or of the wheel

# Recording ids as the session makes them ("20261212-115934-a1b2c3"), or any other plain
# name: letters, digits, '_' and '-' only, so an id can never name a path outside the
# recordings directory (no '/', '\\', '.', '%').
RECORDING_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,63}")
WS_HZ_DEFAULT = 20.0
WS_HZ_MIN, WS_HZ_MAX = 1.0, 60.0
WS_SEND_TIMEOUT_S = 2.0  # [s] a subscriber whose socket takes no data this long is dropped
MAX_SUBSCRIBERS = 64  # WebSocket telemetry subscribers at once; one more gets a 503

# Security schemes, for the OpenAPI docs (module level: FastAPI resolves the annotations
# of dependency functions from the module's globals).
_BEARER = HTTPBearer(auto_error=False, description="Authorization: Bearer <token>")
_QUERY_TOKEN = APIKeyQuery(name="token", auto_error=False, description="?token=<token>")


# ---------------------------------------------------------------------------- JSON
def finite_json(obj: Any) -> Any:
    """``obj`` as plain JSON data with every non-finite number replaced by ``None``
    (numpy scalars and arrays become Python numbers and lists)."""
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, int):
        return obj
    if isinstance(obj, np.generic):
        return finite_json(obj.item())
    if isinstance(obj, np.ndarray):
        return finite_json(obj.tolist())
    if isinstance(obj, Mapping):
        return {str(k): finite_json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple | set | frozenset):
        return [finite_json(v) for v in obj]
    if isinstance(obj, BaseModel):
        return finite_json(obj.model_dump(mode="python"))
    if isinstance(obj, Path):
        return str(obj)
    return str(obj)


def dumps(obj: Any) -> str:
    return json.dumps(finite_json(obj), allow_nan=False, separators=(",", ":"))


class FiniteJSONResponse(JSONResponse):
    """A JSONResponse that turns NaN/inf into null instead of failing with a 500."""

    def render(self, content: Any) -> bytes:
        return dumps(content).encode("utf-8")


# ---------------------------------------------------------------------------- models
StrictFinite = Annotated[float, Field(strict=True, allow_inf_nan=False)]


class StrictParamsUpdate(ParamsUpdate):
    """:class:`ParamsUpdate` with strict types: ``true`` or ``"150"`` is not a number."""

    model_config = ConfigDict(
        extra="forbid",
        strict=True,
        json_schema_extra={"examples": [{"G_H": 200.0}, {"alpha": 2.0, "ramp_s": 1.0}]},
    )


class HandleIn(BaseModel):
    model_config = ConfigDict(
        extra="forbid", json_schema_extra={"examples": [{"x_Hd": [0.4]}, {"x_Hd": [0.3, 0, 0.5]}]}
    )
    x_Hd: list[StrictFinite] = Field(
        description="the human's intended position, one number per human axis (plant frame; "
        "wrist: [rad], Panda: x, y, z [m]); at most 10 m (rad) from the start position",
        max_length=64,
    )
    owner: str | None = Field(
        None,
        pattern=r"^[A-Za-z0-9_.:-]{1,64}$",
        description="who drives (one client at a time holds the handle); another owner gets "
        "409 until the holder releases it or is silent for 0.5 s",
    )
    hold: bool | None = Field(
        None,
        description="true while you keep sending updates (a drag): silence > 0.5 s "
        "then counts as lost input and the simulated human lets go",
    )


class HandleOut(BaseModel):
    x_Hd: list[float] = Field(description="the accepted target")
    source: str = "api"


class ParamsOut(BaseModel):
    params: LiveParams = Field(description="the values in use now (ramping toward target)")
    target_params: LiveParams = Field(description="the values being ramped in")
    ramping: list[str] = Field(description="names of the values still being ramped")
    message: str = ""


class HealthOut(BaseModel):
    status: str = Field(
        "ok", description="'ok', or 'physics not running' when the physics process is down"
    )
    robot: str
    t: float | None
    tick: int
    paused: bool
    realtime: dict[str, Any] | None = Field(
        None,
        description="pacing statistics of the 1 kHz physics loop, with the physics "
        "process's pid, liveness and restarts (null: no physics loop running)",
    )
    server: dict[str, Any] | None = Field(
        None,
        description="the API's load: WebSocket subscribers now, messages skipped for slow "
        "ones, subscribers dropped, requests in progress and refused (503, 401)",
    )


class RunStateOut(BaseModel):
    paused: bool
    t: float | None
    tick: int
    robot: str


class ScenarioOut(BaseModel):
    name: str
    description: str = ""
    robot: str | None = None


class PlayOut(BaseModel):
    scenario: str
    robot: str
    duration_s: float


class RecordStartOut(BaseModel):
    id: str


class RecordStopOut(BaseModel):
    id: str
    url: str
    rows: int


class RecordingOut(BaseModel):
    id: str
    url: str
    bytes: int
    status: str = Field(
        "complete",
        description="'complete' (stopped), or 'recovered (ended early)': cut short by a "
        "crash or a shutdown and recovered from its journal at the next start",
    )
    rows: int | None = Field(None, description="samples it holds (null: unknown)")
    duration_s: float | None = Field(None, description="[s] time it covers (null: unknown)")


class StateOut(BaseModel):
    """The newest telemetry record of each lane (see ``LiveSession.latest``)."""

    model_config = ConfigDict(extra="allow")
    t: float | None
    tick: int
    robot: str
    paused: bool
    handle: list[float | None]
    x_Hd: list[float | None]
    handle_source: str
    home: list[float | None]
    units: dict[str, str]
    autoplay: str | None
    recording: str | None
    slots: dict[str, dict[str, str]] = Field(
        default_factory=dict,
        description="the lane each arm runs: 'fixed' (left) and 'intent' (right) are slot "
        "names; each gives the lane's name, rest policy and description",
    )
    lanes: dict[str, dict[str, Any]] = Field(
        description="the slots 'fixed' (left arm) and 'intent' (right arm): one list per "
        "telemetry field (t, x_Hd, x, xd, x_hat, f, u, tau, q, qd, theta, flags, ...) plus "
        "flag_names; empty before the first tick"
    )
    metrics: dict[str, dict[str, float | None]] = Field(
        description="per lane, over the telemetry window: peak_abs_force, rms_force, "
        "human_work, estimation_rmse, tracking_rmse"
    )
    message: str = ""


class LaneOut(BaseModel):
    name: str = Field(description="the lane's name in the base scenario's [lanes]")
    rest: str = Field(description="its rest policy (fixed, intent, intent_robust, ...)")
    description: str = ""


class LanesOut(BaseModel):
    slots: dict[str, LaneOut] = Field(
        description="what each arm runs: 'fixed' is the left arm's slot, 'intent' the "
        "right's (PUT /api/params with left_lane / right_lane to change them)"
    )
    available: list[LaneOut] = Field(description="every lane of the robot's base scenario")


class InfoOut(BaseModel):
    robot: str
    n_human: int
    axis_names: list[str]
    units: dict[str, str]
    dt: float
    viser_url: str | None
    auth_required: bool


def _doc(model: type[BaseModel], *extra: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses`` for a handler that returns a dict shaped like ``model``
    (documented, not re-validated: values mid-ramp need not pass LiveParams' checks)."""
    out: dict[int | str, dict[str, Any]] = {200: {"model": model}}
    for code in extra:
        out[code] = {"description": _ERR_DESC[code]}
    return out


_ERR_DESC = {
    401: "missing or wrong token",
    404: "unknown name",
    409: "wrong order of calls",
    422: "invalid value (the message names the field)",
}


# ---------------------------------------------------------------------------- helpers
class _RedactToken(logging.Filter):
    """Replaces the value of a ``token=`` query parameter in log records."""

    PATTERN = re.compile(r"(?i)([?&]token=)[^&\s\"']*")

    def filter(self, record: logging.LogRecord) -> bool:
        if isinstance(record.msg, str):
            record.msg = self.PATTERN.sub(r"\1***", record.msg)
        if isinstance(record.args, tuple):
            record.args = tuple(
                self.PATTERN.sub(r"\1***", a) if isinstance(a, str) else a for a in record.args
            )
        return True


def _install_log_redaction() -> None:
    for name in ("uvicorn.access", "uvicorn.error", "uvicorn"):
        lg = logging.getLogger(name)
        if not any(isinstance(f, _RedactToken) for f in lg.filters):
            lg.addFilter(_RedactToken())


def _scenario_entry(path: Path, cache: dict[Path, tuple[float, ScenarioOut]]) -> ScenarioOut:
    mtime = path.stat().st_mtime
    hit = cache.get(path)
    if hit is not None and hit[0] == mtime:
        return hit[1]
    try:
        data = tomllib.loads(path.read_text())
        plant = data.get("plant")
        entry = ScenarioOut(
            name=path.stem,
            description=str(data.get("description", "")),
            robot=str(plant.get("kind")) if isinstance(plant, dict) else None,
        )
    except (OSError, tomllib.TOMLDecodeError, ValueError):
        entry = ScenarioOut(name=path.stem, description="(unreadable scenario file)")
    cache[path] = (mtime, entry)
    return entry


def _validation_detail(errors: list[Any]) -> str:
    parts = []
    for err in errors[:5]:
        loc = [str(p) for p in err.get("loc", ()) if p not in ("body", "query", "path")]
        field = ".".join(loc) or "body"
        parts.append(f"{field}: {err.get('msg', 'invalid')}")
    return "; ".join(parts) or "invalid request"


# ---------------------------------------------------------------------------- app
def create_api(
    session: LiveSessionLike,
    stats: Callable[[], StatsSnapshot] | None = None,
    viser_url: str | None = None,
    static_dir: Path = STATIC_DIR,
    token: str | None = None,
    classroom: Callable[[], dict[str, Any]] | None = None,
    latest_max_age_s: float = LATEST_MAX_AGE_S,
    metrics_max_age_s: float = METRICS_MAX_AGE_S,
    max_subscribers: int = MAX_SUBSCRIBERS,
    max_in_flight: int = MAX_IN_FLIGHT,
) -> FastAPI:
    """The FastAPI app over ``session``. ``stats`` returns the physics thread's pacing
    statistics (``PhysicsThread.stats.as_dict``); ``viser_url`` is the 3D view's address
    (None: not running); ``token`` (None: open) guards every route but /api/health and
    the landing page; ``classroom`` returns the seats of classroom mode (None: not in
    classroom mode). The state document is at most ``latest_max_age_s`` old, its metrics
    ``metrics_max_age_s`` (0 and 0: exact, for tests that tick by hand; app.snapshot);
    ``max_subscribers`` WebSockets and ``max_in_flight`` HTTP requests at once."""
    if token is not None and not token:
        raise ConfigError("must be a non-empty string or None", key="token")
    static_dir = Path(static_dir)
    app = FastAPI(
        title="hri-intent live API",
        description=(
            "Control and observe the live two-lane simulation of Li & Ge (2014): a "
            "'fixed' lane (impedance control with a fixed rest position) and an 'intent' "
            "lane (rest position = the RBF network's estimate of the human's intention), "
            "both fed the same human target x_Hd."
            + (
                " Every endpoint but /api/health needs the token: 'Authorization: Bearer "
                "<token>' or '?token=<token>' (use the Authorize button)."
                if token
                else ""
            )
        ),
        version="0.1.0",
        default_response_class=FiniteJSONResponse,
        docs_url=None,  # served from local files below: /docs works offline
        redoc_url=None,
    )
    install_offline_docs(app)
    app.state.session = session
    snapshots = StateSnapshots(session, dumps, latest_max_age_s, metrics_max_age_s)
    app.state.snapshots = snapshots
    load: dict[str, int] = {
        "ws_subscribers": 0,
        "ws_skipped": 0,
        "ws_dropped_slow": 0,
        "ws_refused_busy": 0,
    }
    app.state.load = load
    app.add_middleware(Guard, token=token, max_in_flight=max_in_flight, stats=load)
    scenario_cache: dict[Path, tuple[float, ScenarioOut]] = {}
    record_lock = threading.Lock()

    # ------------------------------------------------------------------ errors
    @app.exception_handler(RequestValidationError)
    async def _on_validation(_request: Request, exc: RequestValidationError) -> JSONResponse:
        errors = [
            {k: v for k, v in dict(e).items() if k in ("loc", "msg", "type", "input")}
            for e in exc.errors()
        ]
        first = [str(p) for p in (errors[0]["loc"] if errors else ()) if p != "body"]
        return FiniteJSONResponse(
            {
                "detail": _validation_detail(errors),
                "field": ".".join(first) or None,
                "errors": errors,
            },
            status_code=422,
        )

    @app.exception_handler(ConfigError)
    async def _on_config(_request: Request, exc: ConfigError) -> JSONResponse:
        status = 409 if isinstance(exc, HandleBusy) else 422
        return FiniteJSONResponse({"detail": str(exc), "field": exc.key}, status_code=status)

    # ------------------------------------------------------------------ auth
    def _token_ok(headers: Mapping[str, str], query: Mapping[str, str], cookies: Any) -> bool:
        return token_ok(token, headers, query, cookies)

    control: list[Any] = []
    if token is not None:
        _install_log_redaction()

        def require_token(
            request: Request,
            _bearer: Annotated[HTTPAuthorizationCredentials | None, Depends(_BEARER)],
            _query: Annotated[str | None, Depends(_QUERY_TOKEN)],
        ) -> None:
            # The two parameters only document the schemes in OpenAPI ("Authorize"
            # button in /docs); the check itself reads the raw request.
            if not _token_ok(request.headers, request.query_params, request.cookies):
                raise HTTPException(401, AUTH_HELP, headers={"WWW-Authenticate": "Bearer"})

        control = [Depends(require_token)]

    def _run_state() -> dict[str, Any]:
        with session.lock:
            return {
                "paused": session.paused,
                "t": session.t,
                "tick": session.tick_count,
                "robot": session.robot,
            }

    def _params_out() -> dict[str, Any]:
        with session.lock:
            return {
                "params": session.params.model_dump(),
                "target_params": session.target_params.model_dump(),
                "ramping": session.ramping(),
                "message": session.message,
            }

    # ------------------------------------------------------------------ status
    @app.get("/api/health", tags=["status"], responses=_doc(HealthOut))
    def health() -> dict[str, Any]:
        """Liveness: always open (no token), cheap."""
        realtime = None
        if stats is not None:
            try:
                realtime = finite_json(stats())
            except Exception as exc:  # a stats bug must not make the server look dead
                realtime = {"error": f"{type(exc).__name__}"}
        down = isinstance(realtime, dict) and realtime.get("alive") is False
        status = "physics not running" if down else "ok"
        server = dict(load) | {"state_builds": snapshots.builds}
        return {"status": status, **_run_state(), "realtime": realtime, "server": server}

    @app.get(
        "/api/classroom",
        tags=["status"],
        responses={404: {"description": "not in classroom mode (hri serve --classroom N)"}},
    )
    def classroom_status() -> dict[str, Any]:
        """Classroom mode: seats, who holds them, and each seat's pacing statistics."""
        if classroom is None:
            raise HTTPException(404, "not in classroom mode; start with hri serve --classroom N")
        return finite_json(classroom())

    @app.get("/api/info", tags=["status"], responses=_doc(InfoOut))
    def info() -> dict[str, Any]:
        """The robot's human axes and units, the 3D view's address, whether a token is
        needed."""
        with session.lock:
            n = session.info.n_human
            return {
                "robot": session.robot,
                "n_human": n,
                "axis_names": list(axis_names(n)),
                "units": {
                    "force": session.info.force_unit,
                    "position": session.info.position_unit,
                },
                "dt": session.dt,
                "viser_url": viser_url,
                "auth_required": token is not None,
            }

    @app.get("/api/state", tags=["status"], responses=_doc(StateOut))
    async def state() -> Response:
        """The newest telemetry record of both lanes (at most 20 ms old) plus running
        metrics over the telemetry window (20 s; refreshed every second)."""
        text = snapshots.peek() or await run_in_threadpool(snapshots.get)
        return Response(text, media_type="application/json")

    # ------------------------------------------------------------------ params
    @app.get("/api/params", tags=["params"], responses=_doc(ParamsOut))
    def get_params() -> dict[str, Any]:
        return _params_out()

    @app.put(
        "/api/params",
        tags=["params"],
        dependencies=control,
        responses=_doc(ParamsOut, 401, 422),
    )
    def put_params(update: StrictParamsUpdate) -> dict[str, Any]:
        """Change any subset of the live parameters. Continuous values ramp in over
        ``ramp_s``; robot, p and inner_loop rebuild both lanes (restart at rest). A bad
        value (NaN, out of range, wrong type, unknown field) is a 422 naming the field;
        nothing changes then."""
        session.update_params(update)  # ConfigError -> 422 (handler above)
        return _params_out()

    @app.get("/api/lanes", tags=["params"], response_model=LanesOut)
    def lanes() -> dict[str, Any]:
        """The lanes the two arms can run, and what each arm runs now."""
        with session.lock:
            return {
                "slots": {k: v.as_dict() for k, v in session.slots.items()},
                "available": [v.as_dict() for v in session.lane_catalogue.values()],
            }

    # ------------------------------------------------------------------ control
    @app.put(
        "/api/handle",
        tags=["control"],
        dependencies=control,
        response_model=HandleOut,
        responses={401: {"description": _ERR_DESC[401]}, 422: {"description": _ERR_DESC[422]}},
    )
    def put_handle(body: HandleIn) -> HandleOut:
        """Move the human's target (what a browser drag does). Stops an autoplay."""
        n = session.info.n_human
        if len(body.x_Hd) != n:
            raise ConfigError(
                f"needs {n} numbers for the {session.robot}, got {len(body.x_Hd)}", key="x_Hd"
            )
        x = session.set_handle(body.x_Hd, source="api", hold=body.hold, owner=body.owner)
        return HandleOut(x_Hd=[float(v) for v in x], source="api")

    @app.get("/api/handle/lock", tags=["state"])
    def get_handle_lock() -> dict[str, Any]:
        """Who is driving the handle right now."""
        return dict(session.handle_lock())  # a plain dict: the OpenAPI schema stays as it was

    @app.post("/api/handle/release", tags=["control"], dependencies=control)
    def release_handle(owner: str) -> dict[str, Any]:
        """``owner`` lets go of the handle."""
        return {"released": session.release_handle(owner), **session.handle_lock()}

    @app.post("/api/pause", tags=["control"], dependencies=control, response_model=RunStateOut)
    def pause() -> dict[str, Any]:
        session.pause()
        return _run_state()

    @app.post("/api/resume", tags=["control"], dependencies=control, response_model=RunStateOut)
    def resume() -> dict[str, Any]:
        session.resume()
        return _run_state()

    @app.post("/api/reset", tags=["control"], dependencies=control, response_model=RunStateOut)
    def reset() -> dict[str, Any]:
        """Both lanes back to rest at home; estimator, θ̂ and metrics cleared."""
        session.reset()
        return _run_state()

    # ------------------------------------------------------------------ scenarios
    @app.get("/api/scenarios", tags=["scenarios"], response_model=list[ScenarioOut])
    def scenarios() -> list[ScenarioOut]:
        """The scenario files the autoplay can play."""
        names = session.scenario_names()
        return [_scenario_entry(session.scenario_dir / f"{n}.toml", scenario_cache) for n in names]

    @app.post(
        "/api/scenarios/{name}/play",
        tags=["scenarios"],
        dependencies=control,
        response_model=PlayOut,
        responses={404: {"description": _ERR_DESC[404]}, 401: {"description": _ERR_DESC[401]}},
    )
    def play(name: str) -> PlayStarted:
        """Autoplay: the scenario's intention x_Hd(t) drives the handle (switches robot
        if the scenario needs the other one; restarts both lanes at rest)."""
        known = session.scenario_names()
        if name not in known:
            raise HTTPException(404, f"no scenario {name!r}; one of {known}")
        return session.play_scenario(name)

    # ------------------------------------------------------------------ recordings
    def _recording_path(rid: str) -> Path | None:
        if not RECORDING_ID.fullmatch(rid):
            return None
        path = session.recordings.get(rid)
        if path is None:
            base = Path(session.recordings_dir).resolve()
            cand = (base / f"{rid}.csv").resolve()
            if cand.parent != base:
                return None
            path = cand
        return path if path.is_file() else None

    @app.post(
        "/api/record/start",
        tags=["recordings"],
        dependencies=control,
        response_model=RecordStartOut,
        responses={409: {"description": "a recording is already running"}},
    )
    def record_start() -> RecordStartOut:
        """Start recording the human target x_Hd(t) (replayable with ``hri run
        --replay``)."""
        with record_lock:
            running = session.recording
            if running is not None:
                raise HTTPException(
                    409, f"recording {running.id} is already running; stop it first"
                )
            return RecordStartOut(id=session.start_recording())

    @app.post(
        "/api/record/stop",
        tags=["recordings"],
        dependencies=control,
        response_model=RecordStopOut,
        responses={409: {"description": "no recording is running"}},
    )
    def record_stop() -> RecordStopOut:
        with record_lock:
            if session.recording is None:
                raise HTTPException(409, "no recording is running; POST /api/record/start first")
            rec = session.stop_recording()  # ConfigError (disk full, ...) -> 422 naming it
        return RecordStopOut(id=rec.id, url=f"/api/recordings/{rec.id}.csv", rows=rec.samples)

    @app.get("/api/recordings", tags=["recordings"], response_model=list[RecordingOut])
    def recordings() -> list[RecordingOut]:
        """Recordings of this session and earlier ones in the recordings directory,
        including those recovered after a crash (status 'recovered (ended early)')."""
        known = session.recordings
        entries = list_recordings(Path(session.recordings_dir), known, RECORDING_ID)
        return [RecordingOut(**e) for e in entries]

    @app.get(
        "/api/recordings/{rid}.csv",
        tags=["recordings"],
        response_class=FileResponse,
        responses={
            200: {"content": {"text/csv": {}}, "description": "t, x_Hd_<axis>... (CSV)"},
            404: {"description": "no such recording"},
        },
    )
    def recording_csv(rid: str) -> FileResponse:
        path = _recording_path(rid)
        if path is None:
            raise HTTPException(404, "no such recording (see GET /api/recordings)")
        return FileResponse(path, media_type="text/csv", filename=f"{rid}.csv")

    # ------------------------------------------------------------------ websocket
    @app.websocket("/ws/telemetry")
    async def ws_telemetry(ws: WebSocket) -> None:
        """Streams the /api/state record at ``?hz=`` (1..60, default 20) messages per
        second. ``seq`` counts the periods since the connection opened: a client that
        cannot keep up gets fewer messages (``seq`` skips the ones it missed, never a
        backlog); one whose socket takes nothing for WS_SEND_TIMEOUT_S is closed (code
        1013). Beyond ``max_subscribers`` the handshake gets a 503. Messages from the
        client are read and ignored."""
        if not _token_ok(ws.headers, ws.query_params, ws.cookies):
            await _deny(ws, 401, AUTH_HELP, "unauthorized: pass ?token=<token>")
            return
        if load["ws_subscribers"] >= max_subscribers:
            load["ws_refused_busy"] += 1
            msg = f"server busy: {max_subscribers} telemetry subscribers already; retry later"
            await _deny(ws, 503, msg, msg)
            return
        load["ws_subscribers"] += 1
        try:
            await _stream(ws)
        finally:
            load["ws_subscribers"] -= 1

    async def _deny(ws: WebSocket, status: int, detail: str, reason: str) -> None:
        try:
            await ws.send_denial_response(
                FiniteJSONResponse({"detail": detail}, status_code=status)
            )
        except RuntimeError:  # server without the denial-response extension
            await ws.close(code=1008 if status == 401 else 1013, reason=reason[:120])

    async def _stream(ws: WebSocket) -> None:
        await ws.accept()
        raw_hz = ws.query_params.get("hz", str(WS_HZ_DEFAULT))
        try:
            hz = float(raw_hz)
        except ValueError:
            hz = math.nan
        if not (WS_HZ_MIN <= hz <= WS_HZ_MAX):
            msg = f"hz: must be a number in {WS_HZ_MIN:g}..{WS_HZ_MAX:g}"
            with suppress(Exception):
                await ws.send_text(dumps({"error": msg}))
                await ws.close(code=1008, reason=msg)
            return
        period = 1.0 / hz

        client_closed = False

        async def drain() -> None:  # read and drop whatever the client sends
            nonlocal client_closed
            while True:
                message = await ws.receive()
                if message["type"] == "websocket.disconnect":
                    client_closed = True
                    return

        reader = asyncio.ensure_future(drain())
        loop = asyncio.get_running_loop()
        t0 = loop.time()
        seq = 0
        try:
            while not reader.done():
                text = snapshots.peek()
                if text is None:
                    text = await run_in_threadpool(snapshots.get)
                try:  # the shared document with this subscriber's seq spliced in
                    await asyncio.wait_for(
                        ws.send_text(f'{text[:-1]},"seq":{seq}}}'), WS_SEND_TIMEOUT_S
                    )
                except TimeoutError:
                    load["ws_dropped_slow"] += 1
                    with suppress(Exception):
                        await asyncio.wait_for(
                            ws.close(code=1013, reason="too slow: messages not taken"), 1.0
                        )
                    client_closed = True
                    break
                except (WebSocketDisconnect, RuntimeError, OSError):
                    break
                # the next message is the current period's: a late send skips the ones
                # whose periods have passed meanwhile (down-sampling, never a backlog)
                nxt = max(seq + 1, int((loop.time() - t0) / period))
                load["ws_skipped"] += nxt - seq - 1
                seq = nxt
                await asyncio.wait({reader}, timeout=max(0.0, t0 + seq * period - loop.time()))
        except WebSocketDisconnect:
            pass
        finally:
            reader.cancel()
            with suppress(BaseException):
                await reader
            if not client_closed and ws.application_state == WebSocketState.CONNECTED:
                with suppress(Exception):
                    await ws.close()

    # ------------------------------------------------------------------ pages
    def _landing(bad_token: bool = False) -> str:
        index = static_dir / "index.html"
        try:
            text = index.read_text(encoding="utf-8")
        except OSError:
            return "<!doctype html><title>hri-intent</title><p>static/index.html is missing."
        if viser_url:
            u = html.escape(viser_url, quote=True)
            link = (
                f'<a class="big" id="viser-link" href="{u}" target="_blank" rel="noopener">'
                f"Open the 3D view</a> <span class='muted'>({u})</span>"
            )
        else:
            link = (
                '<span class="warn" id="viser-link">The 3D view (viser) is not running '
                "in this server.</span>"
            )
        labs_dir = static_dir / "labs"
        labs = (
            '<a href="/static/labs/">Teaching labs</a>'
            if labs_dir.is_dir()
            else '<span class="muted">Teaching labs (not installed)</span>'
        )
        page = text.replace("<!--VISER_LINK-->", link).replace("<!--LABS_LINK-->", labs)
        if bad_token:
            page = page.replace('data-bad-token="0"', 'data-bad-token="1"')
        return page

    @app.get("/", include_in_schema=False, response_model=None)
    def index(request: Request) -> HTMLResponse | RedirectResponse:
        """The landing page (open). ``?token=`` (its token form) stores a good token in
        the cookie the 3D view's gate uses too, and drops it from the address."""
        given = request.query_params.get("token")
        if token is not None and given is not None:
            if token_ok(token, {}, {"token": given}, None):
                r = RedirectResponse("/", status_code=303)
                r.set_cookie(COOKIE, given, httponly=True, samesite="strict", path="/")
                return r
            return HTMLResponse(_landing(bad_token=True), status_code=401)
        return HTMLResponse(_landing())

    @app.get("/labs", include_in_schema=False, response_model=None)
    def labs() -> RedirectResponse | HTMLResponse:
        if (static_dir / "labs").is_dir():
            return RedirectResponse("/static/labs/")
        return HTMLResponse("<p>No teaching labs are installed.</p>", status_code=404)

    app.mount("/static", StaticFiles(directory=static_dir, html=True, check_dir=False), "static")
    return app
