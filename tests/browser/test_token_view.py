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


def test_view_without_token_is_refused_with_help(token_server, browser, artifacts) -> None:  # type: ignore[no-untyped-def]
    page = browser.new_context().new_page()
    resp = page.goto(token_server.view)
    assert resp is not None and resp.status == 401
    assert "?token=" in page.content()
    page.screenshot(path=str(artifacts / "token_view_refused.png"), timeout=90_000)
    wrong = page.goto(token_server.view + "?token=wrong")
    assert wrong is not None and wrong.status == 401
    page.close()


def test_view_with_token_shows_the_demo(token_server, browser, artifacts) -> None:  # type: ignore[no-untyped-def]
    page = browser.new_context(viewport={"width": 1600, "height": 900}).new_page()
    page.goto(token_server.view + f"?token={TOKEN}")
    page.wait_for_selector("canvas", timeout=60_000)
    page.get_by_text("Fixed-rest impedance").first.wait_for(timeout=60_000)
    page.get_by_text("Intention estimation").first.wait_for(timeout=60_000)
    page.wait_for_timeout(8000)
    assert page.get_by_text("Human force f").count() >= 2
    shot = artifacts / "token_view.png"
    page.screenshot(path=str(shot), timeout=90_000)
    from PIL import Image

    img = np.asarray(Image.open(shot).convert("RGB"))[:, 400:1100]
    assert len(np.unique(img.reshape(-1, 3)[::37], axis=0)) > 200
    page.close()


def test_api_controls_need_the_token_too(token_server) -> None:  # type: ignore[no-untyped-def]
    api = token_server.api
    home = json.loads(urllib.request.urlopen(api + "/api/state", timeout=5).read())["home"]
    body = {"x_Hd": home}
    assert _status(api + "/api/handle", data=body) == 401
    auth = {"Authorization": f"Bearer {TOKEN}"}
    assert _status(api + "/api/handle", headers=auth, data=body) == 200
