"""``python -m hri_labs list | check N [--file PATH] [--duration S] | compare DIR...``
(the same as ``hri lab ...``)."""

from __future__ import annotations

from .cli import main

raise SystemExit(main())
