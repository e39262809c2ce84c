"""The hidden checks of each lab (one module per lab, imported on demand)."""

from __future__ import annotations

import importlib

from ..context import Check


def checks_for(lab: int) -> list[Check]:
    """The ordered checks of lab ``lab``."""
    module = importlib.import_module(f"{__name__}.lab{lab}")
    return list(module.CHECKS)
