"""The submission's process: import the student's file and answer calls, nothing else.

Run as a plain script (``python -I .../sandbox.py FILE``, see
:class:`hri_labs.channel.Submission`), it imports no part of the grader: no check, no
threshold and no verdict lives here, so whatever the submission does to this process at
import or call time (rewriting modules, reading the call stack) reaches nothing that
decides a grade.

Protocol, one JSON object per line: the file descriptors of stdin/stdout are moved away
first, so what the submission prints (fd 1) lands on stderr, never in the protocol.

- first answer: ``{"ready": {"names": {NAME: DESC}}}`` or ``{"import_error": {...}}``;
  DESC is ``{"kind": "function", "params": [[name, kind, has_default, default]]}``,
  ``{"kind": "value", "value": V}`` or ``{"kind": "other", "type": T}``;
- request ``{"call": NAME, "args": [...], "kwargs": {...}}`` → ``{"ok": V}`` or
  ``{"raised": {"type", "message", "line", "code"}}``.

Values travel as JSON: numbers, strings, lists, dicts, and ``{"nd": SHAPE, "v": FLAT}`` for
float arrays; anything else comes back as ``{"type": NAME}``. The grader decodes them into
plain numpy arrays and never unpickles anything from this process.
"""

from __future__ import annotations

import importlib.util
import inspect
import json
import os
import sys
import traceback
from typing import Any

MAX_ITEMS = 2_000_000  # array elements in one answer


def encode(v: Any) -> Any:
    """A JSON-able form of ``v`` (arrays as ``{"nd", "v"}``)."""
    import numpy as np

    if v is None or isinstance(v, bool | str):
        return v
    if isinstance(v, int | float) and type(v) in (int, float, bool):
        return v
    if isinstance(v, np.integer | np.bool_):
        return bool(v) if isinstance(v, np.bool_) else int(v)
    if isinstance(v, np.floating):
        return float(v)
    if isinstance(v, np.generic):
        try:
            return float(v.item())
        except (TypeError, ValueError):
            return {"type": type(v).__name__}
    if isinstance(v, dict):
        return {str(k): encode(x) for k, x in v.items()}
    if isinstance(v, np.ndarray | list | tuple):
        try:
            a = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            if isinstance(v, list | tuple):
                return [encode(x) for x in v]
            return {"type": type(v).__name__}
        if a.size > MAX_ITEMS:
            return {"type": f"array of {a.size} numbers (too large)"}
        return {"nd": list(a.shape), "v": [float(x) for x in a.reshape(-1)]}
    return {"type": type(v).__name__}


def decode(v: Any) -> Any:
    import numpy as np

    if isinstance(v, dict):
        if "nd" in v:
            return np.asarray(v["v"], dtype=float).reshape(v["nd"])
        return {k: decode(x) for k, x in v.items()}
    if isinstance(v, list):
        return [decode(x) for x in v]
    return v


def _where(exc: BaseException, path: str) -> tuple[int | None, str]:
    frames = [fr for fr in traceback.extract_tb(exc.__traceback__) if fr.filename == path]
    if not frames:
        return None, ""
    return frames[-1].lineno, (frames[-1].line or "").strip()


def describe(obj: Any) -> dict[str, Any]:
    if callable(obj):
        params = []
        try:
            for p in inspect.signature(obj).parameters.values():
                has = p.default is not inspect.Parameter.empty
                params.append([p.name, p.kind.name, has, encode(p.default) if has else None])
        except (TypeError, ValueError):
            params = None  # type: ignore[assignment]
        return {"kind": "function", "params": params}
    enc = encode(obj)
    if isinstance(enc, dict) and "type" in enc and len(enc) == 1:
        return {"kind": "other", "type": enc["type"]}
    return {"kind": "value", "value": enc}


def main() -> int:
    path, names = sys.argv[1], sys.argv[2].split(",") if len(sys.argv) > 2 else []
    if sys.path and os.path.dirname(os.path.abspath(__file__)) == os.path.abspath(sys.path[0]):
        del sys.path[0]  # not the grader's folder: the submission's own folder instead
    sys.path.insert(0, os.path.dirname(path))
    rd = os.fdopen(os.dup(0), "r", encoding="utf-8")
    wr = os.fdopen(os.dup(1), "w", encoding="utf-8", buffering=1)
    devnull = os.open(os.devnull, os.O_RDONLY)
    os.dup2(devnull, 0)
    os.dup2(2, 1)  # the submission's prints go to stderr
    sys.stdout = sys.stderr

    def send(obj: Any) -> None:
        try:
            text = json.dumps(obj, allow_nan=True)
        except (TypeError, ValueError) as exc:
            text = json.dumps({"raised": {"type": "EncodeError", "message": str(exc)}})
        wr.write(text + "\n")
        wr.flush()

    spec = importlib.util.spec_from_file_location("submission", path)
    if spec is None or spec.loader is None:
        send({"import_error": {"type": "ImportError", "message": "cannot load the file"}})
        return 2
    module = importlib.util.module_from_spec(spec)
    sys.modules["submission"] = module
    try:
        spec.loader.exec_module(module)
    except SystemExit:
        send({"import_error": {"type": "SystemExit", "message": "calls sys.exit()"}})
        return 2
    except BaseException as exc:
        line, code = _where(exc, path)
        send({"import_error": {"type": type(exc).__name__, "message": str(exc)[:300],
                               "line": line, "code": code}})  # fmt: skip
        return 2
    send({"ready": {"names": {n: describe(getattr(module, n)) for n in names
                              if hasattr(module, n)}}})  # fmt: skip
    for text in rd:
        try:
            req = json.loads(text)
            fn = getattr(module, req["call"])
            args = [decode(a) for a in req.get("args", [])]
            kwargs = {k: decode(v) for k, v in req.get("kwargs", {}).items()}
        except Exception as exc:  # a grader bug, or the submission broke this loop
            send({"raised": {"type": type(exc).__name__, "message": str(exc)[:300]}})
            continue
        try:
            out = fn(*args, **kwargs)
        except BaseException as exc:
            ln, code = _where(exc, path)
            msg = str(exc)[:300]
            send({"raised": {"type": type(exc).__name__, "message": msg, "line": ln,
                             "code": code}})  # fmt: skip
            if isinstance(exc, KeyboardInterrupt | SystemExit):
                return 1
            continue
        send({"ok": encode(out)})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
