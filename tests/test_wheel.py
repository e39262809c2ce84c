"""The wheel works outside the checkout (issue #13, "Done when" 2).

Builds the wheel from a copy of the sources, installs it into a fresh venv in a temporary
folder (dependencies from the package index and pip's cache; nothing of the checkout's
venv), and there, with the working folder outside the checkout and no ``PYTHONPATH``, runs
``hri run paper_time_varying``, ``hri lab list``/``start``/``check 2`` and an ``hri serve``
start-up answered on ``/api/health`` (127.0.0.1, free ports, stopped after). It also
reads the wheel: the shipped data is in it, the instructor's reference solutions are not.

Prints how long each step took (budget: under 5 min in all on the CI machine).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
import zipfile
from pathlib import Path

import pytest

from hri_labs import LABS

from .lab_submissions import LAB2

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[1]
# what a checkout holds besides the sources; never copied into the build
NOT_SOURCES = shutil.ignore_patterns(
    ".*", "build", "dist", "runs", "out", "labwork", "test-artifacts", "__pycache__",
    "*.egg-info", "MUJOCO_LOG.TXT",
)  # fmt: skip
STEP_TIMEOUT = 600.0  # [s] any one step; the whole test stays far below in practice
# [B] what the test writes at its peak: the fresh venv (~1.6 GB), pip's downloads and
# unpacked wheels, the copied sources and a cold numba cache, with a margin
DISK_NEEDED = 3.0e9


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _run(cmd: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=STEP_TIMEOUT, check=False
    )


def _get(url: str) -> tuple[int, bytes]:
    with urllib.request.urlopen(url, timeout=5) as r:  # 127.0.0.1 only
        return int(r.status), r.read()


def _check_wheel_contents(wheel: Path) -> None:
    names = zipfile.ZipFile(wheel).namelist()
    for shipped in (
        "hri_data/scenarios/paper_time_varying.toml",
        "hri_data/populations/wrist.toml",
        "hri_data/studies/ci_wrist_grid.toml",
        "hri_data/static/index.html",
        "hri_data/static/labs/lab2.html",
        "hri_data/labs/lab2.md",
        "hri_data/labs/starters/lab2_update.py",
        "hri_data/labs/starters/lab5_sample_recording.csv",
        "hri_labs/sandbox.py",
    ):
        assert shipped in names, f"{shipped} is not in the wheel"
    assert not [n for n in names if n.startswith("hri_core/labs/")], "labs left in the core"
    assert not [n for n in names if "solutions" in n.split("/")], "reference solutions shipped"
    assert not [n for n in names if n.startswith("tests/")], "the test suite shipped"
    # no file of the wheel defines a lab's function except the starters, which still
    # raise NotImplementedError (as tests/test_lab_grader.py checks in the checkout)
    functions = [next(r for r in LABS[n].required if r[0].islower()) for n in (1, 2, 3, 4)]
    with zipfile.ZipFile(wheel) as z:
        for n in names:
            if not n.endswith(".py"):
                continue
            text = z.read(n).decode("utf-8")
            for fn in functions:
                if re.search(rf"^def {fn}\(", text, re.M):
                    assert n.startswith("hri_data/labs/starters/"), f"{n} defines {fn}"
                    assert "NotImplementedError" in text or "TODO" in text, n


def test_the_wheel_works_in_a_fresh_venv_outside_the_checkout() -> None:
    # removed at the end (the venv is ~1.6 GB; pytest's tmp_path would keep three)
    t_all = time.monotonic()
    times: dict[str, float] = {}
    parent = tempfile.gettempdir()
    free = shutil.disk_usage(parent).free
    if free < DISK_NEEDED:  # a full disk is the machine's state, not the wheel's fault
        pytest.skip(
            f"only {free / 1e9:.2f} GB free in {parent}: a fresh venv with the wheel's "
            f"dependencies needs about {DISK_NEEDED / 1e9:.1f} GB"
        )
    with tempfile.TemporaryDirectory(prefix="hri_wheel_", ignore_cleanup_errors=True) as d:
        _build_install_and_run(Path(d).resolve(), times)
        t0 = time.monotonic()
    times["clean up"] = time.monotonic() - t0
    total = time.monotonic() - t_all
    print(
        "\nwheel test: "
        + ", ".join(f"{k} {v:.1f} s" for k, v in times.items())
        + f"; total {total:.1f} s"
    )


def _build_install_and_run(tmp: Path, times: dict[str, float]) -> None:
    assert not tmp.is_relative_to(REPO), "the temporary folder must be outside the checkout"

    # 1. build the wheel from a copy of the sources (a stale build/ can never leak in)
    t0 = time.monotonic()
    src = tmp / "src"
    shutil.copytree(REPO, src, ignore=NOT_SOURCES)
    dist = tmp / "dist"
    base_env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    r = _run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(dist), str(src)],
        tmp,
        base_env,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    (wheel,) = dist.glob("hri_intent-*.whl")
    _check_wheel_contents(wheel)
    times["build"] = time.monotonic() - t0

    # 2. a fresh venv; the wheel and its dependencies from the index (pip's cache helps)
    t0 = time.monotonic()
    venv = tmp / "venv"
    r = _run([sys.executable, "-m", "venv", str(venv)], tmp, base_env)
    assert r.returncode == 0, r.stderr
    bin_dir = venv / "bin"
    r = _run(
        [str(bin_dir / "python"), "-m", "pip", "install", "-q", "--no-compile", str(wheel)],
        tmp,
        base_env,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    times["install"] = time.monotonic() - t0

    work = tmp / "work"  # the user's folder: outside the checkout, holds nothing
    work.mkdir()
    env = dict(base_env)
    env["PATH"] = f"{bin_dir}{os.pathsep}{env.get('PATH', '')}"
    env["HRI_NUMBA_CACHE"] = str(tmp / "numba")  # a cold cache of its own
    env["HRI_LAB_QUICK"] = "1"
    hri = str(bin_dir / "hri")

    # the checkout is nowhere on sys.path: every package comes from the venv
    probe = (
        "import json, sys, app, hri_core, hri_labs, hri_core.resources as r;"
        "print(json.dumps({'path': sys.path, 'files': [app.__file__, hri_core.__file__,"
        " hri_labs.__file__, str(r.shipped_dir('scenarios'))]}))"
    )
    r = _run([str(bin_dir / "python"), "-c", probe], work, env)
    assert r.returncode == 0, r.stderr
    seen = json.loads(r.stdout)
    assert not [p for p in seen["path"] if p and Path(p).resolve().is_relative_to(REPO)]
    for f in seen["files"]:
        assert Path(f).resolve().is_relative_to(venv.resolve()), f

    # 3. hri run: a shipped scenario by its bare name
    t0 = time.monotonic()
    r = _run([hri, "run", "paper_time_varying", "--out", "out"], work, env)
    assert r.returncode == 0, r.stdout + r.stderr
    summary = json.loads((work / "out" / "summary.json").read_text(encoding="utf-8"))
    assert {"fixed", "intent"} <= set(summary["lanes"])
    assert summary["lanes"]["intent"]["rms_force"] < summary["lanes"]["fixed"]["rms_force"], (
        "the intent lane needs less force than the fixed lane (paper, Fig. 5)"
    )
    times["hri run"] = time.monotonic() - t0

    # 4. the labs: list, start (copy a starter), and a correct lab-2 submission passes
    t0 = time.monotonic()
    r = _run([hri, "lab", "list"], work, env)
    assert r.returncode == 0, r.stdout + r.stderr
    starters = re.search(r"^starters: (\S+)/", r.stdout, re.M)
    assert starters, r.stdout
    assert (Path(starters.group(1)) / "lab2_update.py").is_file()
    r = _run([hri, "lab", "start", "2"], work, env)
    assert r.returncode == 0 and (work / "lab2_update.py").is_file(), r.stdout + r.stderr
    (work / "lab2.py").write_text(LAB2, encoding="utf-8")  # the finished work
    r = _run([hri, "lab", "check", "2", "--file", "lab2.py"], work, env)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "lab 2: all" in r.stdout and "checks passed" in r.stdout, r.stdout
    times["hri lab"] = time.monotonic() - t0

    # 5. hri serve: up, healthy, serving the landing page, the static files, the labs
    t0 = time.monotonic()
    api_port, view_port = _free_port(), _free_port()
    log = (tmp / "serve.log").open("w")
    proc = subprocess.Popen(
        [hri, "serve", "--port", str(view_port), "--api-port", str(api_port)],
        cwd=work,
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,  # the physics child goes with it
    )
    base = f"http://127.0.0.1:{api_port}"
    try:
        health: dict[str, object] = {}
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline and proc.poll() is None:
            try:
                status, body = _get(f"{base}/api/health")
                if status == 200:
                    health = json.loads(body)
                    break
            except OSError:
                pass
            time.sleep(0.5)
        assert health.get("status") == "ok", (tmp / "serve.log").read_text()
        for path, marker in (
            ("/", b"<html"),
            ("/static/style.css", b"{"),
            ("/static/labs/", b"lab2.html"),
            ("/static/labs/lab2.html", b"update"),
        ):
            status, body = _get(base + path)
            assert status == 200 and marker in body, path
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
        log.close()
    times["hri serve"] = time.monotonic() - t0
