"""Teaching labs (issue #5): the grader accepts every reference solution, rejects typical
mistakes of each lab with a helpful hint, answers bad input with exit code 2 and a
one-line message, and every command of every handout runs as written.

How the handout commands are run: every line of every ```bash block of
``docs/labs/*.md`` is one command, run by bash in a sandbox (a temporary folder with
``scenarios`` and ``docs`` linked in, so ``labwork/`` and ``runs/`` land there). ``hri``
is ``<venv>/bin/hri``; ``hri lab`` becomes ``<venv>/bin/python -m hri_labs`` unless
``hri lab --help`` works (the ``lab`` command is not wired into ``hri`` yet). As the
handouts document, ``hri run`` gets ``--duration 2`` when it has no ``--duration``, and
``HRI_LAB_QUICK=1`` is set. Every command must exit 0, except ``hri lab check N --file
labwork/...`` on the copied, unfinished starter, which may exit 1 (never with a
traceback). Lines marked ``# browser`` need ``hri serve``: :func:`test_browser_commands`
starts it (default ports 8000/8080, stopped again by its pid) and runs them; when the
server cannot start it skips with the reason, or fails in CI (``CI=true``).
"""

from __future__ import annotations

import argparse
import http.client
import os
import re
import signal
import socket
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pytest

from hri_labs import DOCS_DIR, LABS, STARTERS_DIR
from hri_labs import cli as lab_cli
from hri_labs.build_pages import STATIC_LABS, STYLE_SHEET, render_all
from hri_labs.recording import write_sample_recording

from .helpers import REPO
from .lab_submissions import CORRECT, write

VENV_BIN = Path(sys.executable).parent
HRI = VENV_BIN / "hri"
HANDOUTS = ["README", *(f"lab{n}" for n in LABS)]
BLOCK = re.compile(r"^```bash\n(.*?)^```", re.M | re.S)
COMMENT = re.compile(r"\s+#[^'\"]*$")


# ------------------------------------------------------------------------------ helpers
def lab(*argv: str) -> int:
    """The lab command through a tiny argparse, as ``hri`` will wire it."""
    parser = argparse.ArgumentParser(prog="hri")
    lab_cli.add_lab_parser(parser.add_subparsers(dest="cmd", required=True))
    args = parser.parse_args(["lab", *argv])
    return int(args.fn(args))


def handout_commands(name: str) -> list[tuple[str, bool]]:
    """(command, needs the browser server) for every line of the handout's bash blocks."""
    text = (DOCS_DIR / f"{name}.md").read_text(encoding="utf-8")
    out = []
    for block in BLOCK.findall(text):
        for line in block.splitlines():
            s = line.strip()
            if s and not s.startswith("#"):
                out.append((s, bool(re.search(r"#\s*browser\b", s))))
    return out


def _hri_lab_prefix() -> str:
    res = subprocess.run([str(HRI), "lab", "--help"], capture_output=True, text=True, check=False)
    if res.returncode == 0:
        return f"{HRI} lab"
    return f"{VENV_BIN / 'python'} -m hri_labs"


HRI_LAB = _hri_lab_prefix()


def translate(cmd: str) -> str:
    m = COMMENT.search(cmd)
    body, comment = (cmd[: m.start()], cmd[m.start() :]) if m else (cmd, "")
    if body.startswith("hri run") and "--duration" not in body:
        body += " --duration 2"
    if body.startswith("hri lab"):
        body = HRI_LAB + body[len("hri lab") :]
    elif body.startswith("hri "):
        body = f"{HRI} {body[4:]}"
    return body + comment


def may_fail_as_unfinished(cmd: str) -> bool:
    """``hri lab check N --file labwork/...`` on the copied starter (labs 1-4)."""
    return re.match(r"^hri lab check [1-4] --file labwork/", cmd) is not None


def sandbox(root: Path) -> Path:
    root.mkdir(parents=True, exist_ok=True)
    for name in ("scenarios", "docs"):
        (root / name).symlink_to(REPO / name)
    return root


def env() -> dict[str, str]:
    return dict(
        os.environ,
        PATH=f"{VENV_BIN}{os.pathsep}{os.environ.get('PATH', '')}",
        HRI_LAB_QUICK="1",
        MPLBACKEND="Agg",
    )


@dataclass
class Ran:
    cmd: str
    rc: int
    out: str
    seconds: float


def run_cmd(cmd: str, cwd: Path, timeout: float = 300.0) -> Ran:
    t0 = time.perf_counter()
    res = subprocess.run(
        ["bash", "-c", translate(cmd)],
        cwd=cwd,
        env=env(),
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )
    return Ran(cmd, res.returncode, res.stdout + res.stderr, time.perf_counter() - t0)


def run_handout(name: str, root: Path) -> list[Ran]:
    box = sandbox(root / name)
    return [run_cmd(cmd, box) for cmd, browser in handout_commands(name) if not browser]


@pytest.fixture(scope="module")
def handout_runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    """Every command of every handout: the handouts two at a time, and the ``# browser``
    lines (against a live ``hri serve``) beside them, since they mostly wait."""
    root = tmp_path_factory.mktemp("handouts")
    with ThreadPoolExecutor(max_workers=3) as pool:
        browser = pool.submit(run_browser_commands, root / "browser")
        futures = {name: pool.submit(run_handout, name, root) for name in HANDOUTS}
        out: dict[str, object] = {name: f.result() for name, f in futures.items()}
        out["browser"] = browser.result()
    return out


# ------------------------------------------------------------------------------ handouts
@pytest.mark.slow
@pytest.mark.parametrize("name", HANDOUTS)
def test_handout_commands_run_as_written(name: str, handout_runs: dict[str, object]) -> None:
    runs = handout_runs[name]
    assert isinstance(runs, list)
    assert runs, f"{name}.md has no commands"
    for r in runs:
        allowed = {0, 1} if may_fail_as_unfinished(r.cmd) else {0}
        assert r.rc in allowed, f"{name}: `{r.cmd}` exited {r.rc}:\n{r.out[-3000:]}"
        assert "Traceback" not in r.out, f"{name}: `{r.cmd}` printed a traceback:\n{r.out}"


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_grader_accepts_correct_submissions(
    n: int, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Correct submissions written for the tests pass every check (self-check draws)."""
    monkeypatch.setenv("HRI_LAB_QUICK", "1")
    rc = lab("check", str(n), "--file", str(write(tmp_path, n)))
    out = capsys.readouterr().out
    assert rc == 0, out
    assert re.search(rf"lab {n}: all \d+ checks passed \(self-check", out), out
    assert "FAIL" not in out


@pytest.mark.slow
def test_grader_accepts_the_sample_recording(handout_runs: dict[str, object]) -> None:
    """docs/labs/README.md's instructor block grades lab 5's generated sample recording
    with a fresh pack: a graded verdict."""
    runs = handout_runs["README"]
    assert isinstance(runs, list)
    r = next(r for r in runs if r.cmd.startswith("hri lab check 5 --pack"))
    assert r.rc == 0 and re.search(r"lab 5: all \d+ checks passed \(graded", r.out), r.out


def test_handouts_cover_the_required_parts() -> None:
    for n in LABS:
        text = (DOCS_DIR / f"lab{n}.md").read_text(encoding="utf-8")
        for part in ("Learning goal", "## Background", "## Steps", "## Questions",
                     "## What you should observe", "## Grading", f"hri lab check {n}",
                     "--duration 2", "HRI_LAB_QUICK=1"):  # fmt: skip
            assert part in text, f"lab{n}.md lacks {part!r}"
        assert re.search(r"eq\. \(?\d+", text), f"lab{n}.md cites no equation"
    for n in (1, 2, 3, 4):
        assert (STARTERS_DIR / LABS[n].starter).is_file()
        assert "TODO" in (STARTERS_DIR / LABS[n].starter).read_text(encoding="utf-8")


def test_static_pages_match_the_handouts() -> None:
    pages = render_all()
    assert set(pages) == {"index.html", *(f"lab{n}.html" for n in LABS)}
    assert STYLE_SHEET.is_file()  # the stylesheet every page links
    for name, text in pages.items():
        assert (STATIC_LABS / name).read_text(encoding="utf-8") == text, (
            f"static/labs/{name} is out of date: python -m hri_labs.build_pages"
        )
    index = pages["index.html"]
    for n in LABS:
        assert f'href="/static/labs/lab{n}.html"' in index
    assert "http" not in re.sub(r"http://127\.0\.0\.1:\d+[/\w.-]*", "", index.split("<main>")[1]), (
        "no external resources (no CDN)"
    )


def test_sample_recording_is_made_by_code(tmp_path: Path) -> None:
    out = write_sample_recording(tmp_path / "sample.csv")
    shipped = STARTERS_DIR / "lab5_sample_recording.csv"
    assert out.read_bytes() == shipped.read_bytes(), (
        "regenerate: python -m hri_labs.recording docs/labs/starters/lab5_sample_recording.csv"
    )


# ------------------------------------------------------------------------------ the CLI
def test_lab_list(capsys: pytest.CaptureFixture[str]) -> None:
    assert lab("list") == 0
    out = capsys.readouterr().out
    for n, info in LABS.items():
        assert f"{n}    {info.title}" in out
    folder = re.search(r"^starters: (\S+)/ ", out, re.M)
    assert folder, out  # where the starters are: the checkout's or the installed ones
    for info in LABS.values():
        assert (Path(folder.group(1)) / info.starter).is_file(), info.starter


def test_lab_start_copies_the_starters_and_never_overwrites(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert lab("start", "4", "--dir", str(tmp_path / "mine")) == 0
    out = capsys.readouterr().out
    copied = sorted(p.name for p in (tmp_path / "mine").iterdir())
    assert copied == ["lab4_phi.py", "lab4_wrist_robust.toml"], out
    for name in copied:
        assert (tmp_path / "mine" / name).read_bytes() == (STARTERS_DIR / name).read_bytes()
    assert "hri lab check 4 --file" in out
    (tmp_path / "mine" / "lab4_phi.py").write_text("# my work\n", encoding="utf-8")
    assert lab("start", "4", "--dir", str(tmp_path / "mine")) == 2
    assert "already exists (not overwritten" in capsys.readouterr().out
    assert (tmp_path / "mine" / "lab4_phi.py").read_text(encoding="utf-8") == "# my work\n"
    assert lab("start", "9") == 2
    assert "error: no lab 9" in capsys.readouterr().out


def test_python_m_entry_point() -> None:
    res = subprocess.run(
        [sys.executable, "-m", "hri_labs", "list"], capture_output=True, text=True, check=False
    )
    assert res.returncode == 0 and "Designing the RBF network" in res.stdout, res.stderr


def _one_line_error(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    rc = lab(*argv)
    out = capsys.readouterr()
    text = out.out + out.err
    assert rc == 2, text
    errors = [ln for ln in text.splitlines() if ln.startswith("error:")]
    assert len(errors) == 1, text
    assert "Traceback" not in text
    return errors[0]


def test_bad_input_is_exit_code_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert "no such file" in _one_line_error(capsys, "check", "1", "--file", str(tmp_path / "x.py"))
    bad = tmp_path / "syntax.py"
    bad.write_text("def limb_force(:\n    pass\n")
    assert "line 1: syntax error" in _one_line_error(capsys, "check", "1", "--file", str(bad))
    imp = tmp_path / "imports.py"
    imp.write_text("import numpy as np\nx = 1 / 0\n")
    msg = _one_line_error(capsys, "check", "2", "--file", str(imp))
    assert "ZeroDivisionError" in msg and "line 2" in msg
    missing = tmp_path / "missing.py"
    missing.write_text("def limb_force(*a):\n    return 0.0\n")
    msg = _one_line_error(capsys, "check", "1", "--file", str(missing))
    assert "predict_fixed_rest_force" in msg and "starters/lab1_limb.py" in msg
    assert "no lab 9" in _one_line_error(capsys, "check", "9")
    assert "--duration" in _one_line_error(capsys, "check", "1", "--duration", "0.1")
    assert "no such file" in _one_line_error(
        capsys, "check", "5", "--file", str(tmp_path / "r.csv")
    )


def test_syntax_error_in_a_child_run_is_one_line(tmp_path: Path) -> None:
    """The same through ``python -m hri_labs`` (what ``hri lab`` will run)."""
    bad = tmp_path / "lab4.py"
    bad.write_text("import numpy as np\ndef phi(J, Jdot, qd, xr_dot, xr_ddot)\n    return 0\n")
    res = subprocess.run(
        [sys.executable, "-m", "hri_labs", "check", "4", "--file", str(bad)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert res.returncode == 2
    assert res.stdout.strip().splitlines()[-1].startswith("error:")
    assert "line 2" in res.stdout and "Traceback" not in res.stdout + res.stderr


def test_endless_loop_fails_one_check_and_the_rest_still_run(tmp_path: Path) -> None:
    """An endless loop hits the per-check limit in the child process; what the file
    prints does not disturb the protocol."""
    f = tmp_path / "loop.py"
    f.write_text(
        CORRECT[2]
        + "\nprint('hello from the student')\n"
        + "_ref = update_weights\n"
        + "def update_weights(W, S, f, alpha, dt, dead_zone=0.0):\n"
        + "    while dead_zone > 0:\n        pass\n"
        + "    return _ref(W, S, f, alpha, dt, dead_zone)\n"
    )
    res = subprocess.run(
        [sys.executable, "-m", "hri_labs", "check", "2", "--file", str(f), "--duration=1.5"],
        capture_output=True, text=True, check=False,
        env=dict(os.environ, HRI_LAB_TIMEOUT="6"),
    )  # fmt: skip
    assert res.returncode == 1, res.stdout + res.stderr
    assert "FAIL  dead zone (Remark 5)" in res.stdout
    assert "did not finish within 6 s" in res.stdout
    assert "PASS  the simulated wrist with your update" in res.stdout
    assert "hello from the student" in res.stderr


# ------------------------------------------------------------------------------ mistakes
def _variant(tmp_path: Path, solution: str, old: str, new: str, name: str) -> Path:
    src = CORRECT[int(solution[3])]
    assert old in src, old
    path = tmp_path / f"{name}.py"
    path.write_text(src.replace(old, new), encoding="utf-8")
    return path


L1, L2, L3, L4 = "lab1_limb.py", "lab2_update.py", "lab3_rbf.py", "lab4_phi.py"
TM7 = "fixed-rest target model (7) on random inputs"
STEP = "direction and size of one step (random p, f, α, dt)"
PHI = "φ_1..φ_4 on 1-DOF and 3×3 Jacobians"
SIGMA_OK = 'SIGMA = {"kind": "constant", "v0": 5.0}'
SIGMA_PAPER = 'SIGMA = {"kind": "exponential", "v0": 0.1, "T": 0.5}'
S_ARR = "np.asarray(S, dtype=float)"
MISTAKES = [
    # (lab, solution, old, new, failing check, words of the hint)
    (1, L1, "+ G_H * (np.asarray(x_Hd) - x)", "- G_H * (np.asarray(x_Hd) - x)",
     "limb force (8) on random inputs", ["spring term has the wrong sign", "x_Hd lies ahead"]),
    (1, L1, "- C_H * np.asarray(xd)", "+ C_H * np.asarray(xd)",
     "limb force (8) on random inputs", ["damping term has the wrong sign", "resists"]),
    (1, L1, "return M_d * np.asarray(xdd) + ", "return ",
     TM7, ["inertia term is missing", "M_d ẍ"]),
    (1, L1, "+ G_d * (np.asarray(x) - x0)", "- G_d * (np.asarray(x) - x0)",
     TM7, ["spring term has the wrong sign", "toward x0"]),
    (1, L1, "G_d * (np.asarray(x) - x0)", "G_d * np.asarray(x)",
     TM7, ["not from the rest position x0", "not the human's target x_Hd"]),
    (2, L2, "return W + dt * alpha", "return W - dt * alpha",
     STEP, ["printed", "work out ∂f/∂x̂_Hd", "which way must x̂_Hd move"]),
    (2, L2, "return W + dt * alpha * f", "return W + alpha * f",
     STEP, ["1000×", "per second"]),
    (2, L2, f"dt * alpha * f * {S_ARR}", f"alpha * f * {S_ARR} / dt", STEP,
     ["1/dt² too large", "denominator"]),
    (2, L2, "if abs(f) < dead_zone:", "if f < dead_zone:",
     "dead zone (Remark 5)", ["compare |f|"]),
    (2, L2, "        return W.copy()", "        return 0 * W",
     "dead zone (Remark 5)", ["set to 0", "does not reset it"]),
    (3, L3, "P = 27 ", "P = 1 ", "number of nodes p", ["p = 1", "in disguise"]),
    (3, L3, "    n = round(p ** (1 / 3))\n", "    return np.zeros((p, 3))\n",
     "centres are distinct and see the data", ["same function", "one basis function"]),
    (3, L3, "    return scale, offset", "    return [1.0, 1.0, 1.0], [0.0, 0.0, 0.0]",
     "no saturation or collapse on the Panda (forces in N)", ["input f spans", "S saturates"]),
    (3, L3, "WIDTH = 1.0 ", "WIDTH = 20.0 ",
     "no saturation or collapse on the wrist", ["near-collapse", "effective rank"]),
    (4, L4, "phi1 = base * (np.linalg.norm(xr_ddot)", "phi1 = base * (np.linalg.norm(xr_dot)",
     PHI, ["‖ẍ_r‖", "(38)", "printed"]),
    (4, L4, "    base = n_ji * n_ji", "    base = n_ji",
     PHI, ["appears only once", "‖J⁻ᵀ‖·‖J⁻¹‖"]),
    (4, L4, "    phi4 = n_ji\n", "    phi4 = n_ji**2\n",
     PHI, ["wrong power in φ_4"]),
    (4, L4, "J.T @ np.linalg.inv(J @ J.T + LAMBDA**2 * np.eye(J.shape[0]))", "np.linalg.pinv(J)",
     "φ_1..φ_4 near a singularity (damped J⁺)", ["damped pseudo-inverse"]),
    (4, L4, SIGMA_OK, SIGMA_PAPER,
     "no chattering, impedance error near the model-based loop", ["switching law", "chatters"]),
]  # fmt: skip


@pytest.mark.parametrize(
    ("n", "solution", "old", "new", "check", "words"),
    MISTAKES,
    ids=[f"lab{m[0]}-{i}" for i, m in enumerate(MISTAKES)],
)
def test_grader_rejects_typical_mistakes(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    n: int,
    solution: str,
    old: str,
    new: str,
    check: str,
    words: list[str],
) -> None:
    monkeypatch.setenv("HRI_LAB_QUICK", "1")
    path = _variant(tmp_path, solution, old, new, f"lab{n}_mistake")
    rc = lab("check", str(n), "--file", str(path))
    out = capsys.readouterr().out
    assert rc == 1, out
    assert f"FAIL  {check}" in out, out
    before, after = out.split(f"FAIL  {check}", 1)
    block = after.split("\n  PASS", 1)[0].split("\n  FAIL", 1)[0]
    flat = " ".join(block.split())
    if "hint: the same cause as above" in flat:  # one hint per cause: shown earlier
        flat = " ".join(before.split())
    for w in words:
        assert w in flat, f"hint lacks {w!r}:\n{block}"


def test_every_coding_lab_rejects_three_mistakes() -> None:
    for n in (1, 2, 3, 4):
        assert sum(m[0] == n for m in MISTAKES) >= 3


TIME = "time strictly increasing, no long gaps"
MOTION = "plausible speeds, no jumps, a real movement"
BAD_RECORDINGS = [
    # (name, edit of the sample's lines, failing check, words)
    ("short", lambda ls: ls[:200], "at least 3 s long", ["record at least 3 s"]),
    ("backwards", lambda ls: [*ls[:100], ls[150], *ls[100:]], TIME, ["does not increase at line"]),
    ("telemetry", lambda ls: ["fixed.t,fixed.x_Hd_x,fixed.x_Hd_y,fixed.x_Hd_z", *ls[1:]],
     "header and numbers", ["telemetry.csv of a run"]),
    ("nan", lambda ls: [*ls[:300], "3.0,nan,0,0.5", *ls[301:]], "header and numbers", ["NaN"]),
    ("jump", lambda ls: [*ls[:300], *(x.replace("0.3", "1.3", 1) for x in ls[300:320]), *ls[320:]],
     MOTION, ["jumps", "in one sample"]),
    ("jump_4cm", lambda ls: [*ls[:300], *(_shift(x, (0.04, 0, 0)) for x in ls[300:])],
     MOTION, ["jumps 0.04", "in one sample"]),
    ("far_40cm", lambda ls: [ls[0], *(_shift(x, (0.1, -0.3, 0.24)) for x in ls[1:])],
     "starts at the handle", ["starts 0.397 m from the handle"]),
    ("spaced_header", lambda ls: ["t ,x_Hd_x,x_Hd_y,x_Hd_z", *ls[1:]], "header and numbers",
     ["spaces around the column name 't '"]),
    ("bom", lambda ls: ["\ufeff" + ls[0], *ls[1:]], "header and numbers",
     ["byte-order mark", "BOM", "Excel"]),
]  # fmt: skip


def _shift(line: str, d: tuple[float, float, float]) -> str:
    c = line.split(",")
    return ",".join([c[0], *(repr(float(v) + dv) for v, dv in zip(c[1:], d, strict=True))])


@pytest.mark.parametrize(
    ("name", "edit", "check", "words"), BAD_RECORDINGS, ids=[b[0] for b in BAD_RECORDINGS]
)
def test_lab5_rejects_bad_recordings(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str, edit: object, check: str,
    words: list[str],
) -> None:  # fmt: skip
    lines = (STARTERS_DIR / "lab5_sample_recording.csv").read_text().splitlines()
    path = tmp_path / f"{name}.csv"
    path.write_text("\n".join(edit(lines)) + "\n", encoding="utf-8")  # type: ignore[operator]
    rc = lab("check", "5", "--file", str(path), "--duration", "1.5")
    out = capsys.readouterr().out
    assert rc == 1, out
    assert f"FAIL  {check}" in out, out
    for w in words:
        assert w in " ".join(out.split()), out


# ------------------------------------------------------------------------------ browser
def _port_free(port: int) -> bool:
    with socket.socket() as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def _wait_health(proc: subprocess.Popen[bytes], timeout: float) -> bool:
    """Poll GET /api/health. http.client keeps the connection alive and this side closes
    it first, so no TIME_WAIT is left on the server's port (urllib's "Connection: close"
    would make the server close first, and the next ``hri serve`` could not bind it)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            return False
        conn = http.client.HTTPConnection("127.0.0.1", 8000, timeout=1)
        try:
            conn.request("GET", "/api/health")
            if conn.getresponse().status == 200:
                return True
        except OSError:
            time.sleep(0.2)
        finally:
            conn.close()
    return False


def _get_page(path: str) -> Ran:
    """A lab page as ``hri serve`` serves it (static/labs/)."""
    conn = http.client.HTTPConnection("127.0.0.1", 8000, timeout=5)
    try:
        conn.request("GET", path)
        resp = conn.getresponse()
        body = resp.read().decode("utf-8", "replace")
    finally:
        conn.close()
    ok = resp.status == 200 and "hri-intent labs" in body and "/static/labs/lab1.html" in body
    return Ran(f"GET {path}", 0 if ok else 1, f"{resp.status} {body[:300]}", 0.0)


def _stop(proc: subprocess.Popen[bytes]) -> None:
    """Ctrl-C (what a user does), then wait until the ports are free again."""
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(15)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline and not (_port_free(8000) and _port_free(8080)):
        time.sleep(0.2)


def run_browser_commands(root: Path) -> list[Ran] | str:
    """The ``# browser`` lines of every handout, against a real ``hri serve`` started with
    the handout's own arguments (stopped again by its pid). Returns the runs, or the
    reason why the server could not be used."""
    probe = subprocess.run(
        [str(HRI), "serve", "--help"], capture_output=True, text=True, check=False
    )
    if probe.returncode != 0:
        return "`hri serve` is not available in this checkout"
    if not (_port_free(8000) and _port_free(8080)):
        return "ports 8000/8080 are taken; the handouts' commands use them"
    ran: list[Ran] = []
    for name in HANDOUTS:
        cmds = [c for c, browser in handout_commands(name) if browser]
        if not cmds:
            continue
        box = sandbox(root / name)
        (box / "labwork").mkdir()
        serve = [c for c in cmds if c.startswith("hri serve")]
        if not serve:
            return f"{name}: browser commands without `hri serve`"
        args = COMMENT.sub("", serve[0]).split()[1:]
        with (box / "serve.log").open("wb") as log:
            proc = subprocess.Popen([str(HRI), *args], cwd=box, env=env(), stdout=log, stderr=log)
            try:
                if not _wait_health(proc, 60.0):
                    text = (box / "serve.log").read_text(errors="replace")[-600:]
                    return f"`hri serve` did not come up for {name}: {text}"
                ran += [_get_page(path) for path in ("/static/labs/", "/static/labs/lab3.html")]
                ran += [
                    run_cmd(c, box, timeout=120.0) for c in cmds if not c.startswith("hri serve")
                ]
            finally:
                _stop(proc)
    return ran


@pytest.mark.slow
def test_browser_commands(handout_runs: dict[str, object]) -> None:
    """The handouts' ``# browser`` lines ran against a live ``hri serve`` (see
    :func:`run_browser_commands`), which also serves the lab pages. If the server could
    not start this is skipped, with the reason, on a developer's machine, and fails in
    CI (``CI=true``), where nothing may hide it."""
    runs = handout_runs["browser"]
    if isinstance(runs, str):
        if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
            pytest.fail(f"CI=true: the labs' server must start: {runs}")
        pytest.skip(runs)
    assert isinstance(runs, list) and runs
    for r in runs:
        assert r.rc == 0, f"`{r.cmd}` exited {r.rc}:\n{r.out[-3000:]}"
        assert "Traceback" not in r.out, r.out
    assert any("all 7 checks passed" in r.out for r in runs), "lab 5 on the REST recording"
