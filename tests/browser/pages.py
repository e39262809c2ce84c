"""Opening the demo's 3D view in a test page, with one timeout for its first view.

Under SwiftShader on two cores the first GUI panels appear 25-50 s after the page
loads, measured on an otherwise idle machine in December 2026 (Chromium 155 and 156,
classroom mode with both seats running); the first test of a fresh checkout also waits
for the session processes' first compile. The timeout leaves room for that on a loaded
CI machine."""

from __future__ import annotations

from typing import Any

VIEW_TIMEOUT_MS = 180_000  # [ms] canvas and lane titles of a freshly opened 3D view


def wait_for_view(
    page: Any, *titles: str, settle_ms: int = 8000, timeout_ms: int = VIEW_TIMEOUT_MS
) -> Any:
    """Wait (each step up to ``timeout_ms`` [ms]) for the 3D canvas and a visible element
    with each of ``titles`` (exact text), then ``settle_ms`` [ms] for the first WebGL
    frames and chart data."""
    page.wait_for_selector("canvas", timeout=timeout_ms)
    for title in titles:
        shown = page.get_by_text(title, exact=True).filter(visible=True)
        shown.first.wait_for(timeout=timeout_ms)
    if settle_ms:
        page.wait_for_timeout(settle_ms)
    return page
