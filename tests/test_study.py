"""hri study: study files, cached plants, engines, results, resume, report.

The CI study is tiny (a handful of 1.5 s wrist runs) and runs on the inline engine, the
local process pool and Ray (started by the test on this machine, loopback only); the
three tables must be identical."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq
import pytest

from hri_core.errors import ConfigError
from hri_core.plants.cache import PlantCache
from hri_core.run import run_scenario
from hri_core.scenario import load_scenario
from hri_core.study.engines import InlineEngine, LocalEngine, make_engine
from hri_core.study.report import stability
from hri_core.study.runner import run_study
from hri_core.study.spec import Study, load_study

from .helpers import REPO, SCENARIOS, wait_for

CI_STUDY = REPO / "studies" / "ci_wrist_grid.toml"


def _study(tmp: Path, body: str, name: str = "s.toml") -> Path:
    p = tmp / name
    p.write_text(body, encoding="utf-8")
    return p


def _key_rows(table: Any) -> list[tuple[str, str]]:
    return [(r["run_id"], r["lane"]) for r in table.select(["run_id", "lane"]).to_pylist()]


# -- cached plants ----------------------------------------------------------------------
@pytest.mark.parametrize("name", ["paper_time_varying", "panda_reach"])
def test_runs_on_cached_plants_match_runs_on_new_plants(name: str) -> None:
    """A plant reused from another run (reset by the lane) gives the very same metrics as
    a new one: nothing of the earlier run leaks into the next."""
    sc = load_scenario(SCENARIOS / f"{name}.toml", ["duration=0.4"])
    other = load_scenario(
        SCENARIOS / f"{name}.toml",
        [
            "duration=0.3",
            "limb.C_H=" + ("[0.6]" if name.startswith("paper") else "[40.0, 40.0, 40.0]"),
        ],
    )
    fresh = run_scenario(sc).summary()["lanes"]
    cache = PlantCache()
    run_scenario(other, plants=cache)
    built = cache.built
    again = run_scenario(sc, plants=cache).summary()["lanes"]
    assert cache.built == built == len(sc.lane_names())  # one per lane, reused
    assert again == fresh


def test_plant_cache_keys_on_what_the_plant_is_built_from() -> None:
    """The hand's mass is part of the simulated plant: another mass, another plant."""
    sc = load_scenario(SCENARIOS / "paper_time_varying.toml")
    cache = PlantCache()
    a = cache.plant(sc, 0)
    assert cache.plant(sc.with_overrides(["limb.G_H=[9.0]"]), 0) is a  # the human only
    assert cache.plant(sc.with_overrides(["limb.M_H=[0.002]"]), 0) is not a
    assert cache.plant(sc.with_overrides(["dt=0.002"]), 0) is not a
    assert cache.plant(sc, 1) is not a  # every lane of a run has its own
    assert cache.built == 4


# -- study files -------------------------------------------------------------------------
def test_runs_are_the_cross_product_of_grid_and_population(tmp_path: Path) -> None:
    p = _study(
        tmp_path,
        """
name = "t"
scenario = "paper_time_varying"
[grid]
"limb.G_H" = [1.0, 2.0, 4.0]
"estimator.alpha_per_sample" = { lo = 0.001, hi = 0.1, n = 3, scale = "log" }
[population]
n = 4
seed = 7
params = { "limb.C_H" = { dist = "uniform", lo = 0.05, hi = 0.2 } }
""",
    )
    st = load_study(p)
    assert st.n_runs == 3 * 3 * 4
    assert st.grid["estimator.alpha_per_sample"] == [0.001, 0.01, 0.1]
    r = st.run(4 * 4 + 2)  # grid point 4 = (G_H index 1, alpha index 1), subject 2
    assert (r.grid_point, r.subject) == (4, 2)
    assert r.values["limb.G_H"] == [2.0]  # broadcast to the wrist's one axis
    assert r.values["estimator.alpha_per_sample"] == 0.01
    assert r.params["limb.G_H"] == 2.0 and r.params["estimator.alpha_per_sample"] == 0.01
    # the subject is the population's subject 2, whatever the grid point
    assert r.values["limb.C_H"] == st.population.subject(2).values["limb.C_H"]  # type: ignore[union-attr]
    assert st.run(2).values["limb.C_H"] == r.values["limb.C_H"]
    data = st.scenario_data(r)
    assert data["limb"]["G_H"] == [2.0] and data["estimator"]["alpha_per_sample"] == 0.01


BAD = {
    "unknown key": ('name = "b"\nscenario = "paper_time_varying"\ngird = 1\n', "gird"),
    "empty grid values": (
        'name = "b"\nscenario = "paper_time_varying"\n[grid]\n"limb.G_H" = []\n',
        "grid.limb.G_H",
    ),
    "empty grid table": ('name = "b"\nscenario = "paper_time_varying"\n[grid]\n', "grid"),
    "grid range lo > hi": (
        'name = "b"\nscenario = "paper_time_varying"\n[grid]\n'
        '"limb.G_H" = { lo = 5.0, hi = 1.0, n = 3 }\n',
        "grid.limb.G_H",
    ),
    "distribution lo > hi": (
        'name = "b"\nscenario = "paper_time_varying"\n[population]\nn = 3\n'
        'params = { "limb.G_H" = { dist = "uniform", lo = 9.0, hi = 1.0 } }\n',
        "population.params.limb.G_H",
    ),
    "no such lane": (
        'name = "b"\nscenario = "paper_time_varying"\nlanes = ["fixed", "intnet"]\n',
        "lanes.1",
    ),
    "bad grid value": (
        'name = "b"\nscenario = "paper_time_varying"\n[grid]\n"limb.G_H" = [1.0, -2.0]\n',
        "grid.limb.G_H",
    ),
    "unknown scenario key in the grid": (
        'name = "b"\nscenario = "paper_time_varying"\n[grid]\n"limb.G_X" = [1.0]\n',
        "grid.limb.G_X",
    ),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_study_files_get_one_line_naming_the_key(tmp_path: Path, case: str) -> None:
    body, key = BAD[case]
    with pytest.raises(ConfigError) as ei:
        load_study(_study(tmp_path, body))
    msg = str(ei.value)
    assert "\n" not in msg
    assert key in msg, msg


def test_bad_population_file_is_named(tmp_path: Path) -> None:
    _study(
        tmp_path,
        'name = "p"\nbase = "paper_time_varying"\nn = 2\n'
        '[params]\n"limb.G_H" = { dist = "loguniform", lo = 3.0, hi = 1.0 }\n',
        "pop.toml",
    )
    p = _study(tmp_path, 'name = "b"\n[population]\nfile = "pop.toml"\n')
    with pytest.raises(ConfigError, match=r"pop\.toml.*params\.limb\.G_H.*lo > hi"):
        load_study(p)


def test_cli_reports_a_bad_study_in_one_line(tmp_path: Path) -> None:
    p = _study(tmp_path, BAD["no such lane"][0])
    proc = subprocess.run(
        [sys.executable, "-m", "app.cli", "study", str(p), "--out", str(tmp_path / "o")],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "lanes.1" in lines[0] and "intnet" in lines[0], proc.stderr
    assert not (tmp_path / "o").exists()  # nothing ran


def test_engine_options_are_checked() -> None:
    with pytest.raises(ConfigError, match="--workers"):
        make_engine("local", 0)
    with pytest.raises(ConfigError, match="--address"):
        make_engine("local", None, "127.0.0.1:6379")


# -- engines give the same table ---------------------------------------------------------
@pytest.fixture(scope="module")
def inline_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Study, Path]:
    out = tmp_path_factory.mktemp("inline")
    st = load_study(CI_STUDY)
    res = run_study(st, out, InlineEngine())
    assert res.done == st.n_runs and res.errors == 0
    return st, out


def test_local_pool_and_ray_give_the_inline_table(
    inline_run: tuple[Study, Path], tmp_path: Path
) -> None:
    st, out = inline_run
    ref = pq.read_table(out / "results.parquet")
    assert ref.num_rows == st.n_runs * len(st.lanes)
    local = LocalEngine(2)
    run_study(st, tmp_path / "local", local, report=False)
    assert local.restarts == 0
    assert pq.read_table(tmp_path / "local" / "results.parquet").equals(ref)
    from hri_core.study.ray_engine import RayEngine, import_ray

    ray_mod = import_ray(local=True)
    ray = RayEngine(2)
    assert ray.connect(ray_mod)  # Ray on this machine, no dashboard
    try:
        bound = _listening(("gcs_server", "raylet", "ray::"))
        assert bound, "no Ray server found listening"
        assert all(addr.startswith(("127.0.0.1:", "[::ffff:127.0.0.1]:")) for addr in bound), bound
        run_study(st, tmp_path / "ray", ray, report=False)
    finally:
        ray_mod.shutdown()
    assert pq.read_table(tmp_path / "ray" / "results.parquet").equals(ref)
    # the CSV is the same table
    csv_ref = (out / "results.csv").read_text()
    assert (tmp_path / "local" / "results.csv").read_text() == csv_ref
    assert (tmp_path / "ray" / "results.csv").read_text() == csv_ref


def _listening(names: tuple[str, ...]) -> list[str]:
    """Local addresses of the listening TCP sockets of processes named ``names``."""
    out = subprocess.run(["ss", "-ltnpH"], capture_output=True, text=True, check=True).stdout
    return [line.split()[3] for line in out.splitlines() if any(f'"{n}' in line for n in names)]


def test_table_has_parameters_metrics_and_ratios(inline_run: tuple[Study, Path]) -> None:
    st, out = inline_run
    rows = pq.read_table(out / "results.parquet").to_pylist()
    by = {(r["run_id"], r["lane"]): r for r in rows}
    r = by[("r000004", "intent")]
    run = st.run(4)
    assert r["limb.G_H"] == run.params["limb.G_H"] and r["limb.C_H"] == run.params["limb.C_H"]
    fixed = by[("r000004", "fixed")]
    assert r["peak_abs_force_over_fixed"] == r["peak_abs_force"] / fixed["peak_abs_force"]
    assert fixed["peak_abs_force_over_fixed"] is None  # the reference lane has no ratio
    assert r["steps"] == 1500 and r["status"] == "ok"
    # a row is what a plain run of that run's scenario gives
    from hri_core.scenario import Scenario

    sc = Scenario.from_dict(st.scenario_data(run), st.base_dir)
    m = run_scenario(sc).summary()["lanes"]["intent"]
    assert m["peak_abs_force"] == r["peak_abs_force"]
    assert m["human_work"] == r["human_work"]


def test_worst_runs_rerun_from_their_scenario_files(inline_run: tuple[Study, Path]) -> None:
    _, out = inline_run
    html = (out / "report.html").read_text()
    files = sorted((out / "scenarios").glob("r*.toml"))
    assert files
    rows = {(r["run_id"], r["lane"]): r for r in pq.read_table(out / "results.parquet").to_pylist()}
    f = files[0]
    assert f"hri run {out}/scenarios/{f.name}" in html
    summary = run_scenario(load_scenario(f)).summary()["lanes"]
    for lane, m in summary.items():
        assert m["peak_abs_force"] == rows[(f.stem, lane)]["peak_abs_force"]


def test_report_is_self_contained(inline_run: tuple[Study, Path]) -> None:
    _, out = inline_run
    html = (out / "report.html").read_text()
    assert html.count("<svg") >= 2  # ratio distributions and the grid map
    # nothing to fetch: no script, no stylesheet, no reference other than in-page ones
    assert "<script" not in html and "<link" not in html and "@import" not in html
    assert not re.search(r"url\((?!#)", html)
    assert not re.search(r"(?:src|href)=[\"'](?!#|data:)", html)  # in-page or inline data
    assert 'name = "ci_wrist_grid"' in html  # the study file itself


def test_stability_classification() -> None:
    ok = {"status": "ok", "stable": True, "diverged": False, "chatter": False}
    assert stability(ok) == "ok"
    assert stability({**ok, "stable": False, "chatter": True}) == "chatter"
    assert stability({**ok, "stable": False, "diverged": True, "chatter": True}) == "diverged"
    assert stability({"status": "error"}) == "error"


def test_the_ci_grid_finds_the_unstable_corner(inline_run: tuple[Study, Path]) -> None:
    """The stiff-damped human (C_H = 0.8 N·m·s/rad, beyond the ~0.4 bound of DESIGN.md)
    makes the intent lane unstable; the fixed lane stays calm. The verdict columns are
    hri_core.metrics.stability's, against the fixed lane of the same run."""
    from hri_core.metrics import CHATTER_TV_RATIO

    _, out = inline_run
    rows = pq.read_table(out / "results.parquet").to_pylist()
    verdict = {(r["limb.G_H"], r["limb.C_H"], r["lane"]): stability(r) for r in rows}
    assert verdict[(1.0, 0.8, "intent")] in ("chatter", "diverged")
    assert verdict[(1.0, 0.05, "intent")] == "ok" and verdict[(1.0, 0.8, "fixed")] == "ok"
    for r in rows:
        tv = r.get("tau_total_variation_per_s_over_fixed")
        if r["lane"] != "fixed" and not r["diverged"]:
            assert r["chatter"] == (tv > CHATTER_TV_RATIO)
        assert r["stable"] == (not r["diverged"] and not r["chatter"])


def test_telemetry_is_kept_per_run_on_request(tmp_path: Path) -> None:
    p = _study(
        tmp_path,
        'name = "tel"\nscenario = "paper_time_varying"\nset = { duration = 0.2 }\n'
        '[grid]\n"limb.G_H" = [1.0, 2.0]\n',
    )
    st = load_study(p)
    run_study(st, tmp_path / "o", InlineEngine(), telemetry=True, report=False)
    files = sorted((tmp_path / "o" / "telemetry").glob("*.parquet"))
    assert [f.stem for f in files] == ["r000000", "r000001"]
    tel = pq.read_table(files[1])
    assert tel.num_rows == 200
    assert {"fixed.t", "fixed.f_angle", "intent.f_angle", "intent.x_hat_angle"} <= set(
        tel.column_names
    )


def test_a_folder_never_mixes_two_studies(tmp_path: Path) -> None:
    a = _study(tmp_path, 'name = "a"\nscenario = "paper_time_varying"\nset = { duration = 0.1 }\n')
    b = _study(
        tmp_path,
        'name = "a"\nscenario = "paper_time_varying"\nset = { duration = 0.2 }\n',
        "b.toml",
    )
    run_study(load_study(a), tmp_path / "o", InlineEngine(), report=False)
    with pytest.raises(ConfigError, match="--out"):
        run_study(load_study(b), tmp_path / "o", InlineEngine(), report=False)


# -- resume ------------------------------------------------------------------------------
RESUME_STUDY = """
name = "resume"
scenario = "paper_time_varying"
set = { duration = 2.0, "intention.reaches.0.start" = 0.2, "intention.reaches.0.duration" = 1.0 }
[grid]
"limb.G_H" = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
"limb.C_H" = [0.05, 0.1, 0.15]
"""


def _journal_runs(out: Path) -> int:
    j = out / "journal.jsonl"
    return j.read_bytes().count(b"\n") if j.exists() else 0


def _study_cmd(p: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "app.cli", "study", str(p), "--out", str(out), *extra]


def _check_complete(st: Study, out: Path) -> None:
    table = pq.read_table(out / "results.parquet")
    keys = _key_rows(table)
    assert len(keys) == len(set(keys))  # no duplicate row
    want = [(f"r{i:06d}", ln) for i in range(st.n_runs) for ln in st.lanes]
    assert keys == want  # no missing row, in order
    assert set(table.column("status").to_pylist()) == {"ok"}
    assert _journal_runs(out) == st.n_runs  # each run journaled once


def test_killed_study_resumes_without_duplicate_or_missing_rows(tmp_path: Path) -> None:
    p = _study(tmp_path, RESUME_STUDY)
    st = load_study(p)
    out = tmp_path / "o"
    proc = subprocess.Popen(
        _study_cmd(p, out, "--workers", "1", "--quiet"), cwd=REPO, start_new_session=True
    )
    try:
        wait_for(lambda: _journal_runs(out) >= 3, timeout=120, what="three finished runs")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the study and its worker, mid-run
        proc.wait(10)
    first = _journal_runs(out)
    assert 3 <= first < st.n_runs, "the study finished before it could be killed"
    again = subprocess.run(
        _study_cmd(p, out, "--workers", "1"), cwd=REPO, capture_output=True, text=True, timeout=300
    )
    assert again.returncode == 0, again.stderr
    assert f"{first} done before, {st.n_runs - first} now" in again.stdout
    _check_complete(st, out)


def _workers_of(pid: int) -> list[int]:
    """Child processes of ``pid`` that are forks of it (the pool's workers)."""
    me = Path(f"/proc/{pid}/cmdline").read_bytes()
    kids = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        for c in (task / "children").read_text().split():
            try:
                if Path(f"/proc/{c}/cmdline").read_bytes() == me:
                    kids.append(int(c))
            except OSError:
                continue
    return kids


def test_a_killed_worker_is_replaced_and_its_run_redone(tmp_path: Path) -> None:
    p = _study(tmp_path, RESUME_STUDY)
    st = load_study(p)
    out = tmp_path / "o"
    proc = subprocess.Popen(
        _study_cmd(p, out, "--workers", "2", "--quiet"),
        cwd=REPO,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        wait_for(lambda: _journal_runs(out) >= 2, timeout=120, what="two finished runs")
        workers = _workers_of(proc.pid)
        assert workers, "no worker process found"
        os.kill(workers[0], signal.SIGKILL)
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 0, err
    assert "a worker died" in err
    _check_complete(st, out)


def test_resume_cuts_a_torn_journal_line(tmp_path: Path) -> None:
    from hri_core.study.results import Journal

    j = Journal(tmp_path)
    j.append(0, [{"lane": "fixed", "x": 1.0}])
    j.close()
    with (tmp_path / "journal.jsonl").open("a") as fh:
        fh.write('{"run": 1, "rows": [{"lane"')  # a kill mid-write
    assert list(Journal(tmp_path).finished()) == [0]
    j2 = Journal(tmp_path)
    j2.append(1, [{"lane": "fixed", "x": 2.0}])
    j2.close()
    assert {k: v[0]["x"] for k, v in Journal(tmp_path).finished().items()} == {0: 1.0, 1: 2.0}


def test_shipped_studies_are_valid() -> None:
    for f in sorted((REPO / "studies").glob("*.toml")):
        st = load_study(f)
        assert st.n_runs >= 1, f
        json.dumps(st.fingerprint())


def test_progress_reports_every_run(tmp_path: Path) -> None:
    p = _study(
        tmp_path,
        'name = "pr"\nscenario = "paper_time_varying"\nset = { duration = 0.05 }\n'
        '[grid]\n"limb.G_H" = [1.0, 2.0, 3.0]\n',
    )
    seen: list[tuple[int, int, int]] = []
    run_study(
        load_study(p),
        tmp_path / "o",
        InlineEngine(),
        progress=lambda f, n, new, el: seen.append((f, n, new)),
        report=False,
    )
    assert seen == [(0, 3, 0), (1, 3, 1), (2, 3, 2), (3, 3, 3)]


def test_panda_alpha_sweep_reports_a_line_over_the_grid(tmp_path: Path) -> None:
    st = load_study(REPO / "studies" / "ci_panda_alpha.toml")
    res = run_study(st, tmp_path / "o", InlineEngine())
    rows = pq.read_table(tmp_path / "o" / "results.parquet").to_pylist()
    assert [r["estimator.alpha"] for r in rows if r["lane"] == "intent"] == [1.0, 3.5, 12.0]
    assert all(r["status"] == "ok" for r in rows)
    html = (tmp_path / "o" / "report.html").read_text()
    assert res.report is not None and html.count("<svg") == 2


def test_population_study_rows_carry_subject_and_sampled_values(tmp_path: Path) -> None:
    p = _study(
        tmp_path,
        """
name = "pop"
scenario = "paper_time_varying"
lanes = ["fixed", "intent"]
set = { duration = 0.3 }
[population]
n = 3
seed = 11
params = { "limb.G_H" = { dist = "loguniform", lo = 1.0, hi = 10.0 } }
[[population.behaviours]]
name = "slow"
set = { "intention.reaches.0.duration" = 2.5 }
[[population.behaviours]]
name = "fast"
set = { "intention.reaches.0.duration" = 0.8 }
""",
    )
    st = load_study(p)
    run_study(st, tmp_path / "o", InlineEngine(), report=False)
    rows = pq.read_table(tmp_path / "o" / "results.parquet").to_pylist()
    assert [(r["subject"], r["lane"]) for r in rows] == [
        (i, ln) for i in range(3) for ln in ("fixed", "intent")
    ]
    assert st.population is not None
    for r in rows:
        s = st.population.subject(r["subject"])
        assert r["behaviour"] == s.behaviour
        assert r["limb.G_H"] == s.values["limb.G_H"][0]
        assert r["intention.reaches.0.duration"] == s.values["intention.reaches.0.duration"]
