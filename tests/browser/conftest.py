"""A real `hri serve` on 127.0.0.1 and headless Debian Chromium driven by Playwright.

Skipped (with the reason) only when /usr/bin/chromium is absent; scripts/test.sh
installs it, so CI runs these. Screenshots land in test-artifacts/."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
import urllib.request
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from .chromium import CHROMIUM, CHROMIUM_ARGS, free_port

REPO = Path(__file__).resolve().parents[2]
ARTIFACTS = REPO / "test-artifacts"


class Server:
    """``hri serve`` on free ports; ``extra`` adds command-line options."""

    def __init__(self, extra: tuple[str, ...] = ()) -> None:
        self.port = free_port()
        self.api_port = free_port()
        self.log = tempfile.NamedTemporaryFile("w+", suffix=".log", delete=False)
        self.proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "app.cli",
                "serve",
                "--port",
                str(self.port),
                "--api-port",
                str(self.api_port),
                *extra,
            ],
            cwd=REPO,
            stdout=self.log,
            stderr=subprocess.STDOUT,
        )
        self.api = f"http://127.0.0.1:{self.api_port}"
        self.view = f"http://127.0.0.1:{self.port}/"
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"hri serve exited: {Path(self.log.name).read_text()}")
            try:
                with urllib.request.urlopen(self.api + "/api/health", timeout=1):
                    return
            except OSError:
                time.sleep(0.1)
        raise RuntimeError("hri serve did not answer in 120 s")

    def stop(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


@pytest.fixture(scope="module")  # one demo running at a time: two cores
def server() -> Iterator[Server]:
    srv = Server()
    yield srv
    srv.stop()


TOKEN = "classroom-token-123"


@pytest.fixture(scope="module")  # one demo running at a time: two cores
def token_server() -> Iterator[Server]:
    """A demo started with ``--token``: the 3D view sits behind the token gate."""
    srv = Server(("--token", TOKEN))
    yield srv
    srv.stop()


@pytest.fixture(scope="module")  # one demo running at a time: two cores
def classroom_server() -> Iterator[Server]:
    """A demo in classroom mode with two seats."""
    srv = Server(("--classroom", "2"))
    yield srv
    srv.stop()


@pytest.fixture(scope="session")
def browser() -> Iterator[Any]:
    if not os.path.exists(CHROMIUM):
        pytest.skip(f"{CHROMIUM} missing (scripts/test.sh installs Debian's chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        # Playwright gives every launch a fresh, empty profile (its own user-data-dir)
        b = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        yield b
        b.close()


@pytest.fixture()
def new_page(browser: Any) -> Iterator[Callable[..., Any]]:
    """``new_page(width, height)``: a page in a browser context of its own. Every
    context a test opened is closed when it ends, failed or not, so that a page left
    rendering WebGL does not slow down the tests after it."""
    contexts: list[Any] = []

    def make(width: int = 1600, height: int = 900) -> Any:
        ctx = browser.new_context(viewport={"width": width, "height": height})
        contexts.append(ctx)
        return ctx.new_page()

    yield make
    for ctx in contexts:
        try:
            ctx.close()
        except Exception:  # the browser may be gone already: nothing left to close
            pass


@pytest.fixture()
def artifacts() -> Path:
    ARTIFACTS.mkdir(exist_ok=True)
    return ARTIFACTS
