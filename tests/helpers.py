"""Shared test helpers (no fixtures with hidden state)."""

from __future__ import annotations

import asyncio
import json
import time
import urllib.request
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
SCENARIOS = REPO / "scenarios"


def run_async(coro: Any) -> Any:
    """``asyncio.run(coro)`` on a thread of its own: works whatever event loop the test
    runner's thread may have left running (Playwright's sync API keeps one)."""
    import threading

    out: dict[str, Any] = {}

    def target() -> None:
        try:
            out["value"] = asyncio.run(coro)
        except BaseException as exc:  # re-raised in the caller
            out["error"] = exc

    t = threading.Thread(target=target)
    t.start()
    t.join()
    if "error" in out:
        raise out["error"]
    return out.get("value")


def load_benchmark(name: str) -> Any:
    """The module ``benchmarks/<name>.py`` (tests smoke-run the benchmarks' functions)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, REPO / "benchmarks" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    import sys

    sys.modules[name] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


def wait_for(cond: Any, timeout: float = 20.0, what: str = "condition") -> None:
    """Poll ``cond()`` every 50 ms; fail naming ``what`` after ``timeout`` [s]."""
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def http_get(url: str) -> Any:
    """GET a JSON document from the demo server (browser tests)."""
    with urllib.request.urlopen(url, timeout=10) as r:
        return json.loads(r.read())


def http_send(url: str, method: str, body: Any = None) -> Any:
    """Send a JSON body with ``method`` and return the JSON answer (browser tests)."""
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(
        url, data=data, method=method, headers={"content-type": "application/json"}
    )
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.loads(r.read())


def drive_panda_policy(
    sc: Any,
    assist: Any,
    force: Any,
    steps: int,
    frac: float = 0.0,
    v0: Any = None,
    jl: Any = None,
) -> tuple[Any, Any]:
    """Step the Panda's robust rest policy (``hri_core.rest_policy.rest_step``) from rest
    for ``steps`` steps with the constant measured force ``force`` (3,) [N], the joints at
    ``frac`` of their speed limits, the rest point's velocity reset to ``v0`` (3,) [m/s]
    each step when given, and the joint-limit rows ``jl`` (none when not given); returns
    its estimator and its state array."""
    import numpy as np

    from hri_core.rest_policy import N_STATE, REST_POLICIES, pack_rest_params, rest_step
    from hri_core.run import build_lanes

    lane = build_lanes(sc, 1, ["intent_robust"])["intent_robust"]
    e = lane.estimator
    e.reset(np.zeros(3))
    rp = pack_rest_params(e.params, assist, sc.dt)
    state = np.zeros((N_STATE, 3))
    aw = np.array([1.0, 1.0, frac])
    S, r = np.zeros(e.params.p), np.zeros(3)
    rows = np.empty((0, 5)) if jl is None else jl
    f0 = np.asarray(force, dtype=float)
    for _ in range(steps):
        if v0 is not None:
            e.ref[1] = v0
        rest_step(
            REST_POLICIES["intent_robust"], rp, e.alpha_signed, np.empty((2, 0)), e.W,
            e.centers, e.inv_width2, e.inv_scale, e.offset, e.ref, e.assist_mass, state,
            aw, f0.copy(), np.zeros(3), np.zeros(3), S, r, lane.imp[3:5, :3], rows,
        )  # fmt: skip
    return e, state
