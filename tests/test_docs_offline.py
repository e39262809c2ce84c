"""/docs and /redoc reference no asset outside this server (issue #14, item 6): every
src/href of the page is a local path, and those paths are served."""

from __future__ import annotations

import re

from fastapi.testclient import TestClient

from app.api import create_api
from app.session import LiveSession


def test_docs_pages_load_only_local_assets() -> None:
    client = TestClient(create_api(LiveSession("wrist")))
    for page in ("/docs", "/redoc"):
        r = client.get(page)
        assert r.status_code == 200, page
        urls = re.findall(r"""(?:src|href|url)\s*[=:]\s*['"]([^'"]+)['"]""", r.text)
        assert urls, page
        assert not re.search(r"https?://", r.text), f"{page} names a remote address"
        for u in urls:
            assert u.startswith("/"), (page, u)
            got = client.get(u)
            assert got.status_code == 200, (page, u)
            assert len(got.content) > 100, (page, u)
    js = client.get("/docs-assets/swagger-ui-bundle.js").text
    assert "SwaggerUIBundle" in js
