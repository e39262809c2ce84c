"""The grader's side of the narrow channel to a submission (see :mod:`.sandbox`).

:class:`Submission` starts the student's file in a child process of its own
(``python -I sandbox.py FILE``), with an environment stripped of the grader's settings
and a scratch folder as working directory. The checks call the student's functions
through :meth:`Submission.call`: arguments in, plain numbers and float arrays out. The
time the submission takes is counted against :attr:`Submission.budget` (the grader's own
simulation time is not); when it runs out the child is killed and the next call starts
a fresh one (a new import), so an endless loop costs one check.

Nothing crosses back but JSON: the grader never unpickles, imports or executes anything
the submission produced, and the child holds no check, threshold or verdict.
"""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import BadInput, CheckTimeout, StudentError

SANDBOX = Path(__file__).resolve().parent / "sandbox.py"
IMPORT_TIMEOUT = 20.0  # [s]
MAX_LINE = 256 * 1024 * 1024  # [bytes] one answer
SECRET_ENV = ("HRI_LAB_",)  # grader settings the submission never sees


@dataclass(frozen=True)
class Foreign:
    """A value the submission returned that is not numbers (its type name only)."""

    type_name: str


@dataclass(frozen=True)
class Param:
    name: str
    kind: str  # inspect.Parameter kind name
    has_default: bool
    default: Any


def _decode(v: Any) -> Any:
    if isinstance(v, dict):
        if set(v) == {"nd", "v"}:
            shape = [int(s) for s in v["nd"]]
            return np.asarray(v["v"], dtype=float).reshape(shape)
        if set(v) == {"type"}:
            return Foreign(str(v["type"]))
        return {str(k): _decode(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_decode(x) for x in v]
    if v is None or isinstance(v, bool | int | float | str):
        return v
    return Foreign(type(v).__name__)


def _encode(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        a = np.asarray(v, dtype=float)
        return {"nd": list(a.shape), "v": a.reshape(-1).tolist()}
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, list | tuple):
        return [_encode(x) for x in v]
    if isinstance(v, dict):
        return {str(k): _encode(x) for k, x in v.items()}
    return v


def child_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(SECRET_ENV)}
    env.update(PYTHONUNBUFFERED="1", PYTHONDONTWRITEBYTECODE="1", MPLBACKEND="Agg")
    return env


class Submission:
    """A student's file loaded in its own process. ``names`` are what the lab requires
    (and optional names it reads). ``stderr`` receives what the submission prints."""

    def __init__(
        self,
        path: Path,
        names: tuple[str, ...],
        stderr: Callable[[str], None] | None = None,
    ) -> None:
        self.path = path.resolve()
        self.names = names
        self.stderr = stderr or (lambda s: (sys.stderr.write(s), sys.stderr.flush()))
        self.budget = float("inf")  # [s] the submission's time left in this check
        self.described: dict[str, dict[str, Any]] = {}
        self.calls = 0
        self._proc: subprocess.Popen[bytes] | None = None
        self._buf = b""
        self._tmp: tempfile.TemporaryDirectory[str] | None = None

    # -------------------------------------------------------------------- lifecycle
    def start(self) -> None:
        """Start the child and import the file; :class:`BadInput` when it cannot."""
        self.close()
        self._tmp = tempfile.TemporaryDirectory(prefix="hri_lab_sub_")
        self._proc = subprocess.Popen(
            [sys.executable, "-I", str(SANDBOX), str(self.path), ",".join(self.names)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            cwd=self._tmp.name,
            env=child_env(),
            start_new_session=True,
        )
        self._buf = b""
        err = self._proc.stderr
        assert err is not None
        threading.Thread(target=self._pump, args=(err,), daemon=True).start()
        try:
            msg = self._read(time.monotonic() + IMPORT_TIMEOUT)
        except CheckTimeout:
            self.close()
            raise BadInput(
                f"{self.path.name}: importing it took longer than {IMPORT_TIMEOUT:.0f} s "
                "(top-level code that never ends? put experiments under `if __name__ == "
                '"__main__":`)'
            ) from None
        except StudentError as exc:
            self.close()
            raise BadInput(f"{self.path.name}: the submission's process {exc.detail}") from None
        if "import_error" in msg:
            e = msg["import_error"]
            self.close()
            if e.get("type") == "SystemExit":
                raise BadInput(f"{self.path.name}: calls sys.exit() while being imported")
            where = f" (line {e['line']}: {e.get('code', '')})" if e.get("line") else ""
            raise BadInput(
                f"{self.path.name}: importing it raised {e.get('type')}: {e.get('message')}{where}"
            )
        self.described = dict(msg.get("ready", {}).get("names", {}))

    def _pump(self, stream: Any) -> None:
        for raw in iter(stream.readline, b""):
            self.stderr(raw.decode("utf-8", "replace"))
        stream.close()

    def close(self) -> None:
        proc, self._proc = self._proc, None
        if proc is not None:
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except (ProcessLookupError, PermissionError):
                    proc.kill()
            proc.wait()
            for s in (proc.stdin, proc.stdout):
                if s is not None:
                    s.close()
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def __enter__(self) -> Submission:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -------------------------------------------------------------------- what it defines
    def has(self, name: str) -> bool:
        return name in self.described

    def kind(self, name: str) -> str:
        return str(self.described.get(name, {}).get("kind", "missing"))

    def value(self, name: str) -> Any:
        """A module-level constant (decoded), or :class:`Foreign` for other objects."""
        d = self.described.get(name, {})
        if d.get("kind") == "value":
            return _decode(d.get("value"))
        if d.get("kind") == "function":
            return Foreign("function")
        return Foreign(str(d.get("type", "missing")))

    def params(self, name: str) -> list[Param] | None:
        d = self.described.get(name, {})
        ps = d.get("params")
        if ps is None:
            return None
        return [Param(str(p[0]), str(p[1]), bool(p[2]), _decode(p[3])) for p in ps]

    # -------------------------------------------------------------------- calls
    def call(self, name: str, *args: Any, **kwargs: Any) -> Any:
        """Call ``name`` in the child. Raises :class:`StudentError` (it raised, or the
        child died) or :class:`CheckTimeout` (the deadline passed; the child is gone)."""
        if self.budget <= 0:
            raise CheckTimeout()
        if self._proc is None or self._proc.poll() is not None:
            self.start()
        proc = self._proc
        assert proc is not None and proc.stdin is not None
        req = json.dumps({"call": name, "args": _encode(list(args)), "kwargs": _encode(kwargs)})
        self.calls += 1
        try:
            proc.stdin.write(req.encode() + b"\n")
            proc.stdin.flush()
        except (BrokenPipeError, OSError):
            self.close()
            raise StudentError(f"the process running {name}() ended", "") from None
        t0 = time.monotonic()
        try:
            msg = self._read(t0 + self.budget)
        except CheckTimeout:
            self.close()
            raise
        finally:
            self.budget -= time.monotonic() - t0
        if "raised" in msg:
            e = msg["raised"]
            where = (
                f" (line {e['line']} of {self.path.name}: {e.get('code', '')})"
                if e.get("line")
                else ""
            )
            raise StudentError(
                f"{name}() raised {e.get('type')}: {e.get('message')}{where}",
                "",
                exc_type=str(e.get("type")),
            )
        return _decode(msg.get("ok"))

    def _read(self, deadline: float) -> dict[str, Any]:
        proc = self._proc
        assert proc is not None and proc.stdout is not None
        fd = proc.stdout.fileno()
        while b"\n" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0:
                raise CheckTimeout()
            ready, _, _ = select.select([fd], [], [], min(left, 1.0))
            if not ready:
                continue
            chunk = os.read(fd, 1 << 20)
            if not chunk:
                rc = proc.wait()
                self._proc = None
                raise StudentError(f"ended unexpectedly (exit code {rc})", "")
            self._buf += chunk
            if len(self._buf) > MAX_LINE:
                self.close()
                raise StudentError("sent an answer larger than 256 MB", "")
        line, self._buf = self._buf.split(b"\n", 1)
        try:
            msg = json.loads(line.decode("utf-8", "replace"))
        except json.JSONDecodeError:
            self.close()
            raise StudentError("broke the grader's protocol", "") from None
        if not isinstance(msg, dict):
            self.close()
            raise StudentError("broke the grader's protocol", "")
        return msg
