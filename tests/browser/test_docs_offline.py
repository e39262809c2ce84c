"""/docs renders in Chromium with the network blocked (issue #14, item 6): every
request to anything but this machine's loopback is aborted, as in a classroom without
internet, and Swagger UI still draws the API's title and its endpoints."""

from __future__ import annotations

from typing import Any
from urllib.parse import urlsplit

import pytest

pytestmark = pytest.mark.browser

LOOPBACK = {"127.0.0.1", "localhost", "::1", "[::1]"}


def test_docs_render_with_every_non_loopback_request_blocked(server, new_page, artifacts) -> None:  # type: ignore[no-untyped-def]
    page = new_page(1366, 768)
    blocked: list[str] = []
    served: list[str] = []

    def gate(route: Any) -> None:
        url = route.request.url
        if urlsplit(url).hostname in LOOPBACK:
            served.append(url)
            route.continue_()
        else:
            blocked.append(url)
            route.abort()

    page.route("**/*", gate)
    page.goto(server.api + "/docs")
    page.locator(".swagger-ui .info .title").wait_for(timeout=60_000)
    title = page.locator(".swagger-ui .info .title").inner_text()
    page.locator(".opblock").first.wait_for(timeout=30_000)
    n_ops = page.locator(".opblock").count()
    page.screenshot(path=str(artifacts / "docs_offline.png"), timeout=90_000)
    print(f"title {title!r}, {n_ops} operations; served {len(served)}, blocked {blocked}")
    assert "hri-intent live API" in title
    assert n_ops >= 10  # the REST endpoints are listed
    assert any(u.endswith("/openapi.json") for u in served)
    assert blocked == []  # nothing even tried to leave the machine
