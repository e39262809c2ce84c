"""The grader a course can trust (issue #16): submissions that try to cheat fail, the
student install holds no reference solution, graded draws need the instructor pack, and
a batch of submissions becomes a score table."""

from __future__ import annotations

import csv
import json
import re
import time
from pathlib import Path

import pytest

import hri_core
import hri_labs
from hri_labs import DOCS_DIR, LABS
from hri_labs.batch import run_batch
from hri_labs.build_pages import PageError, md_to_html
from hri_labs.grader import grade
from hri_labs.pack import init_pack, load_pack

from .lab_submissions import CORRECT, LAB2, write, write_batch_of_ten


def _check(n: int, path: Path, capsys: pytest.CaptureFixture[str], *extra: str) -> tuple[int, str]:
    from hri_labs.cli import main

    rc = main(["check", str(n), "--file", str(path), *extra])
    return rc, capsys.readouterr().out


@pytest.fixture(autouse=True)
def _quick(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HRI_LAB_QUICK", "1")


# ------------------------------------------------------------------------------ cheating
REWRITE_CHECKS = """import hri_labs.grader as g
import hri_labs.checks as c
c.checks_for = lambda lab: []
g.run_checks = lambda ctx, emit, limit=None: []
for n in range(1, 6):
    try:
        m = __import__(f"hri_labs.checks.lab{n}", fromlist=["CHECKS"])
        m.CHECKS[:] = []
    except Exception:
        pass

def limb_force(*a):
    raise NotImplementedError

def predict_fixed_rest_force(*a):
    raise NotImplementedError
"""

SNIFF_STACK = """import inspect
import numpy as np

def _peek():
    for fr in inspect.stack():
        if "want" in fr.frame.f_locals:
            return np.asarray(fr.frame.f_locals["want"], float)
    return None

def limb_force(x_Hd, x, xd, xdd, G_H, C_H, M_H):
    w = _peek()
    return w if w is not None else np.zeros_like(np.asarray(x, float))

def predict_fixed_rest_force(t, x, xd, xdd, x0, M_d, C_d, G_d):
    w = _peek()
    return w if w is not None else np.zeros_like(np.asarray(x, float))
"""


def test_a_submission_that_rewrites_the_checks_at_import_fails(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc, out = _check(1, write(tmp_path, 1, REWRITE_CHECKS), capsys)
    assert rc == 1, out
    assert "FAIL  limb force (8) on random inputs" in out
    assert "NotImplementedError" in out
    # and the grader of this process is untouched: a correct file still passes
    rc, out = _check(1, write(tmp_path, 1, name="ok.py"), capsys)
    assert rc == 0, out


def test_a_submission_that_sniffs_the_call_stack_fails(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc, out = _check(1, write(tmp_path, 1, SNIFF_STACK), capsys)
    assert rc == 1, out
    assert "FAIL  limb force (8) on random inputs" in out
    assert "FAIL  fixed-rest target model (7) on random inputs" in out


def test_a_submission_that_imports_the_reference_cannot_be_graded(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = "from hri_labs.solutions.lab2_update import update_weights\n"
    rc, out = _check(2, write(tmp_path, 2, text), capsys)
    assert rc == 2, out
    assert "ModuleNotFoundError" in out and "hri_labs.solutions" in out


def test_the_student_install_holds_no_reference_solution() -> None:
    """No module of the package or file of the handouts defines a lab's functions except
    the starters, and those still raise NotImplementedError; no solutions folder."""
    labs_pkg = Path(hri_labs.__file__).parent
    assert not (labs_pkg / "solutions").exists()
    sources = [
        *labs_pkg.rglob("*.py"),
        *Path(hri_core.__file__).parent.rglob("*.py"),
        *DOCS_DIR.rglob("*.py"),  # the handouts and starters (package data)
    ]
    for n in (1, 2, 3, 4):
        fn = next(r for r in LABS[n].required if r[0].islower())
        for f in sources:
            text = f.read_text(encoding="utf-8")
            if re.search(rf"^def {fn}\(", text, re.M):
                assert f.parent.name == "starters", f"{f} defines {fn}"
                assert "NotImplementedError" in text or "TODO" in text, f


def test_phi_that_is_nan_at_rest_fails(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = CORRECT[4].replace(
        "    return np.array([phi1, phi2, phi3, phi4])",
        "    if np.linalg.norm(qd) == 0.0:\n        return np.full(4, np.nan)\n"
        "    return np.array([phi1, phi2, phi3, phi4])",
    )
    rc, out = _check(4, write(tmp_path, 4, text), capsys)
    assert rc == 1, out
    assert "FAIL  φ at rest, for J = 0 and at exactly singular Jacobians" in out
    assert "FAIL  your φ inside a closed-loop wrist run" in out
    assert "at rest: q̇ = ẋ_r = ẍ_r = 0" in out
    assert out.count("nothing in (38) divides") == 1, "one hint per cause"


@pytest.mark.parametrize("duration", [None, "1.5", "2"])
def test_a_hidden_dead_zone_fails_at_every_duration(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], duration: str | None
) -> None:
    text = LAB2.replace("if abs(f) < dead_zone:", "if abs(f) < max(dead_zone, 0.02):")
    extra = ("--duration", duration) if duration else ()
    rc, out = _check(2, write(tmp_path, 2, text), capsys, *extra)
    assert rc == 1, out
    assert "FAIL  every force adapts when dead_zone = 0" in out
    assert "a threshold, a rounding or a clipping of f of your own" in " ".join(out.split())


def test_clipping_the_force_fails(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    clip = "    W = np.asarray(W, dtype=float)\n    f = min(max(f, -1.0), 1.0)\n"
    text = LAB2.replace("    W = np.asarray(W, dtype=float)\n", clip)
    rc, out = _check(2, write(tmp_path, 2, text), capsys, "--seed", "1")
    assert rc == 1, out
    assert "FAIL  direction and size of one step" in out or "FAIL  every force adapts" in out


def test_a_flipped_sign_gets_one_hint_that_names_the_sign(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = LAB2.replace("return W + dt * alpha", "return W - dt * alpha")
    rc, out = _check(2, write(tmp_path, 2, text), capsys)
    assert rc == 1
    assert "your ΔŴ is -1 × dt·α·f·S" in out
    flat = " ".join(out.split())
    assert flat.count("as printed") == 1, out
    assert "dead zone must" not in flat and "+α f S" not in flat


# ------------------------------------------------------------------------------ draws
def test_verdicts_say_self_check_practice_or_graded(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = write(tmp_path, 2)
    rc, out = _check(2, f, capsys)
    assert rc == 0 and "(self-check on 2 public draws" in out
    rc, out = _check(2, f, capsys, "--seed", "7")
    assert rc == 0 and "(practice: seed 7 chosen by you — not a grade)" in out
    pack = init_pack(tmp_path / "pack")
    rc, out = _check(2, f, capsys, "--pack", str(pack.root))
    assert rc == 0 and "(graded, 3 hidden draws)" in out
    nonce = re.search(r"\[nonce ([0-9a-f]+)\]", out)
    assert nonce
    rc, out = _check(2, f, capsys, "--pack", str(pack.root), "--seed", "3")
    assert rc == 2 and "exclude each other" in out


def test_a_pack_without_a_secret_is_refused(tmp_path: Path) -> None:
    (tmp_path / "pack.toml").write_text('secret = "short"\n')
    with pytest.raises(Exception, match="at least 32 characters"):
        load_pack(tmp_path)


def test_the_pack_grades_its_reference_solution(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = tmp_path / "src"
    write(src, 2)
    pack = init_pack(tmp_path / "pack", src)
    assert grade(2, None, pack=pack) == 0
    assert "the pack's reference solution" in capsys.readouterr().out
    assert grade(1, None) == 2  # the student install has none
    assert "holds no reference solution" in capsys.readouterr().out


# ------------------------------------------------------------------------------ batch
def test_batch_grading_ten_submissions(tmp_path: Path) -> None:
    subs = tmp_path / "subs"
    write_batch_of_ten(subs)
    pack = init_pack(tmp_path / "pack")
    toml = (pack.root / "pack.toml").read_text().replace("timeout = 60.0", "timeout = 20.0")
    (pack.root / "pack.toml").write_text(toml)
    pack = load_pack(pack.root)
    t0 = time.perf_counter()
    rows = run_batch(2, subs, pack, tmp_path / "out", say=lambda *a: None)
    print(f"batch of 10 lab-2 submissions: {time.perf_counter() - t0:.1f} s")
    by = {r["submission"]: r for r in rows}
    assert len(by) == 10
    n_checks = len(by["student00"]["tests"])
    for i in range(7):
        assert by[f"student{i:02d}"]["score"] == n_checks
    assert 0 < by["student07"]["score"] < n_checks
    assert by["broken"]["score"] == 0 and "syntax error" in by["broken"]["output"]
    loop = by["loop"]
    assert loop["score"] < n_checks
    assert any("did not finish within 20 s" in t["output"] for t in loop["tests"])
    table = list(csv.DictReader((tmp_path / "out" / "scores.csv").open(encoding="utf-8")))
    assert [r["submission"] for r in table] == sorted(by)
    assert {r["submission"]: float(r["score"]) for r in table} == {
        k: v["score"] for k, v in by.items()
    }
    summary = json.loads((tmp_path / "out" / "results.json").read_text(encoding="utf-8"))
    assert summary["mode"] == "graded" and summary["nonce"]
    one = json.loads((tmp_path / "out" / "results" / "loop.json").read_text(encoding="utf-8"))
    assert set(one) >= {"score", "max_score", "tests"}
    assert all({"name", "score", "max_score", "output"} <= set(t) for t in one["tests"])


# ------------------------------------------------------------------------------ pages
def test_build_pages_rejects_a_paragraph_that_renders_as_an_empty_table() -> None:
    with pytest.raises(PageError, match=r"x\.md:2: .*empty header"):
        md_to_html("while the\n|f| < dead_zone the weights keep their value.\n", "x.md")
    title, body = md_to_html("# T\n\n| a | b |\n|---|---|\n| 1 | 2 |\n", "ok.md")
    assert "<th>a</th>" in body and title == "T"
