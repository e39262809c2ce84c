"""What `hri run` tells a first-time user (issue #14, item 8): shipped scenarios by bare
name, a list of them for an unknown name, a suggestion for a misspelt key and for a
per-axis value given as a scalar, and a metrics table whose every row is aligned."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from app.cli import main
from hri_core.errors import ConfigError
from hri_core.scenario import load_scenario, resolve_scenario_path, shipped_scenarios

from .helpers import REPO, SCENARIOS

PAPER = SCENARIOS / "paper_time_varying.toml"


def _error_line(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    assert main(argv) == 2
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(lines) == 1, lines
    return lines[0]


def test_unknown_scenario_name_lists_the_shipped_ones(capsys, tmp_path) -> None:  # type: ignore[no-untyped-def]
    line = _error_line(capsys, ["run", "paper_time_varyin", "--out", str(tmp_path / "o")])
    assert line == (
        "error: scenario: no scenario file or shipped scenario named 'paper_time_varyin'; "
        "did you mean paper_time_varying? shipped: " + ", ".join(shipped_scenarios())
    )
    assert "paper_time_varying" in shipped_scenarios()
    assert not (tmp_path / "o").exists()


def test_shipped_scenario_resolves_by_bare_name_and_paths_still_work(tmp_path) -> None:  # type: ignore[no-untyped-def]
    assert resolve_scenario_path("paper_time_varying") == PAPER.resolve()
    assert resolve_scenario_path(str(PAPER)) == PAPER.resolve()
    own = tmp_path / "mine.toml"
    own.write_text(PAPER.read_text().replace('name = "paper_time_varying"', 'name = "mine"'))
    assert resolve_scenario_path(own) == own.resolve()


def test_run_by_bare_name(tmp_path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "o"
    proc = subprocess.run(
        [sys.executable, "-m", "app.cli", "run", "paper_time_varying", "--duration", "0.5",
         "--out", str(out), "--telemetry", "none"],
        capture_output=True, text=True, timeout=600, cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "scenario: paper_time_varying" in proc.stdout
    assert (out / "summary.json").is_file()
    assert not list(out.glob("telemetry.*"))  # --telemetry none


def test_misspelt_key_override_gets_a_suggestion(capsys, tmp_path) -> None:  # type: ignore[no-untyped-def]
    line = _error_line(
        capsys, ["run", "paper_time_varying", "--set", "limb.G_HH=[1.0]", "--out", str(tmp_path)]
    )
    assert line == (
        "error: paper_time_varying.toml: limb.G_HH: unknown key; did you mean G_H? "
        "(see scenarios/README.md for the keys)"
    )


def test_misspelt_key_in_a_file_is_reported_as_the_spelling_not_the_missing_key(
    tmp_path,
) -> None:  # type: ignore[no-untyped-def]
    bad = tmp_path / "bad.toml"
    text = PAPER.read_text()
    assert re.search(r"^G_H = ", text, re.M)
    bad.write_text(re.sub(r"^G_H = ", "G_HH = ", text, count=1, flags=re.M))
    with pytest.raises(ConfigError) as err:
        load_scenario(bad)
    assert str(err.value) == (
        "bad.toml: limb.G_HH: unknown key; did you mean G_H? (see scenarios/README.md for the keys)"
    )


def test_a_scalar_for_a_per_axis_value_suggests_a_list(capsys, tmp_path) -> None:  # type: ignore[no-untyped-def]
    line = _error_line(
        capsys, ["run", "paper_time_varying", "--set", "limb.G_H=-1", "--out", str(tmp_path)]
    )
    assert line == (
        "error: paper_time_varying.toml: limb.G_H: Input should be a valid list (got -1); "
        "a per-axis value is a list, one entry per human axis: write [-1]"
    )


def test_metric_table_rows_are_named_and_aligned(tmp_path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "o"
    proc = subprocess.run(
        [sys.executable, "-m", "app.cli", "run", str(PAPER), "--duration", "2",
         "--out", str(out), "--telemetry", "none"],
        capture_output=True, text=True, timeout=600, cwd=REPO,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    table = lines[1 : lines.index(next(ln for ln in lines if ln.startswith("real-time")))]
    assert "_intent_over_fixed" not in proc.stdout  # no raw summary.json keys
    ratio_rows = [ln for ln in table if ln.endswith("   ratio")]
    assert [ln[:24].rstrip() for ln in ratio_rows] == [
        "peak |f| / fixed",
        "RMS f / fixed",
        "human work / fixed",
    ]
    # every row: a 24-character label, then one right-aligned cell per lane, as wide as
    # the longest lane name needs (at least 14 characters)
    names = table[0][24:].split()[:-1]  # the lanes (the last word is "unit")
    assert names[0] == "fixed" and len(names) >= 2
    w = max(14, *(len(n) + 2 for n in names))
    edge = 24 + w * len(names)
    for ln in table[1:]:
        for k in range(len(names)):
            cell = ln[24 + w * k : 24 + w * (k + 1)]
            assert len(cell) == w and cell[-1] != " " and cell[0] == " ", (k, ln)
        assert ln[edge : edge + 3] == "   ", ln


def test_telemetry_option_is_checked(capsys, tmp_path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(SystemExit):
        main(["run", "paper_time_varying", "--every", "0", "--out", str(tmp_path)])
    assert "--every: must be >= 1, got 0" in capsys.readouterr().err
    assert not Path(tmp_path / "summary.json").exists()
