"""The 3D view behind the token gate (``hri serve --token``, as a non-loopback bind
gets automatically): refused without the token, with a message saying how to pass it;
the full demo with it, in a real browser."""

from __future__ import annotations

import json
import urllib.error
import urllib.request
from typing import Any

import numpy as np
import pytest

from .conftest import TOKEN
from .pages import VIEW_TIMEOUT_MS, wait_for_view

pytestmark = pytest.mark.browser


def _status(url: str, headers: dict[str, str] | None = None, data: Any = None) -> int:
    body = None if data is None else json.dumps(data).encode()
    req = urllib.request.Request(
        url, data=body, headers=headers or {}, method="PUT" if body else "GET"
    )
    req.add_header("content-type", "application/json")
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status
    except urllib.error.HTTPError as exc:
        return exc.code


def test_view_without_token_is_refused_with_help(token_server, new_page, artifacts) -> None:  # type: ignore[no-untyped-def]
    page = new_page(1280, 720)
    resp = page.goto(token_server.view)
    assert resp is not None and resp.status == 401
    assert "?token=" in page.content()
    page.screenshot(path=str(artifacts / "token_view_refused.png"), timeout=VIEW_TIMEOUT_MS)
    wrong = page.goto(token_server.view + "?token=wrong")
    assert wrong is not None and wrong.status == 401
    page.close()


def test_view_with_token_shows_the_demo(token_server, new_page, artifacts) -> None:  # type: ignore[no-untyped-def]
    page = new_page(1600, 900)
    page.goto(token_server.view + f"?token={TOKEN}")
    wait_for_view(page, "Fixed-rest impedance", "Robust intention estimation")
    assert page.get_by_text("Human force f").count() >= 2
    shot = artifacts / "token_view.png"
    page.screenshot(path=str(shot), timeout=VIEW_TIMEOUT_MS)
    from PIL import Image

    img = np.asarray(Image.open(shot).convert("RGB"))[:, 400:1100]
    assert len(np.unique(img.reshape(-1, 3)[::37], axis=0)) > 200
    page.close()


def test_api_controls_and_reads_need_the_token_too(token_server) -> None:  # type: ignore[no-untyped-def]
    api = token_server.api
    auth = {"Authorization": f"Bearer {TOKEN}"}
    assert _status(api + "/api/state") == 401 and _status(api + "/api/recordings") == 401
    req = urllib.request.Request(api + "/api/state", headers=auth)
    home = json.loads(urllib.request.urlopen(req, timeout=5).read())["home"]
    body = {"x_Hd": home}
    assert _status(api + "/api/handle", data=body) == 401
    assert _status(api + "/api/handle", headers=auth, data=body) == 200


def test_landing_page_asks_for_the_token_and_keeps_it(token_server, new_page, artifacts) -> None:  # type: ignore[no-untyped-def]
    """The landing page shows its token form while /api/state says 401; after the token
    is entered the live status fills in, and a reload keeps it (the cookie)."""
    page = new_page(1000, 900)
    page.goto(token_server.api + "/")
    page.wait_for_selector("#token-box:not([hidden])", timeout=30_000)
    assert "locked" in page.inner_text("#status-line")
    page.screenshot(path=str(artifacts / "landing_token_prompt.png"), timeout=VIEW_TIMEOUT_MS)
    page.fill("#token-box input[name=token]", "wrong-token")
    page.click("#token-box button")
    page.wait_for_selector("#token-wrong:not([hidden])", timeout=30_000)
    page.fill("#token-box input[name=token]", TOKEN)
    page.click("#token-box button")
    page.wait_for_function(
        "document.getElementById('status-line').textContent.includes('t = ')", timeout=30_000
    )
    assert page.is_hidden("#token-box") and TOKEN not in page.url
    page.reload()
    page.wait_for_function(
        "document.getElementById('status-line').textContent.includes('t = ')", timeout=30_000
    )
    page.screenshot(path=str(artifacts / "landing_token_unlocked.png"), timeout=VIEW_TIMEOUT_MS)
    assert page.goto(token_server.api + "/api/recordings").status == 200  # the cookie
    page.close()
