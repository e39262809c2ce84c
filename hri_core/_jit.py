"""One place that decides how the 1 kHz kernels are compiled.

The numerical blocks (limb, estimator, impedance reference, controllers, safety) are
plain functions on numpy arrays, compiled with numba so that a lane step costs a few
microseconds instead of the ~60 µs a numpy-call-per-operation loop costs (docs/design.md,
"Measured facts"). ``NUMBA_DISABLE_JIT=1`` runs them as ordinary Python for debugging.

Compiled kernels are cached on disk. numba keys a cached function on its own file only,
so a kernel that calls a kernel of another file would keep a stale copy after that file
changed; the cache folder is therefore keyed on a hash of every source file of
``hri_core`` (``HRI_NUMBA_CACHE`` overrides the parent folder).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numba

F = TypeVar("F", bound=Callable[..., Any])


def _cache_dir() -> Path:
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for src in sorted(root.rglob("*.py")):
        h.update(src.relative_to(root).as_posix().encode())
        h.update(src.read_bytes())
    base = Path(os.environ.get("HRI_NUMBA_CACHE", Path.home() / ".cache" / "hri-intent"))
    return base / f"numba-{h.hexdigest()[:16]}"


numba.config.CACHE_DIR = str(_cache_dir())  # type: ignore[attr-defined]


def kernel(fn: F) -> F:
    """Compile ``fn`` for the hot loop (no Python objects, cached on disk)."""
    return numba.njit(cache=True, fastmath=False, nogil=True)(fn)  # type: ignore[return-value]
