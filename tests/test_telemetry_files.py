"""Telemetry files (issue #14, item 10): a long replay as Parquet is several times
smaller than its CSV and loads back to the values written; rows can be thinned."""

from __future__ import annotations

import numpy as np
import pytest

from hri_core.errors import ConfigError
from hri_core.run import run_scenario
from hri_core.scenario import load_scenario, replay_scenario
from hri_core.telemetry import read_telemetry, write_telemetry

from .helpers import SCENARIOS


@pytest.fixture(scope="module")
def replay_50s(tmp_path_factory):  # type: ignore[no-untyped-def]
    """A 50 s recorded handle path (a slow 3-D Lissajous, as a hand would draw) replayed
    on the Panda: what `hri run --replay` of a browser recording writes."""
    folder = tmp_path_factory.mktemp("replay")
    t = np.arange(0.0, 50.0, 0.01)
    home = np.array([0.307, 0.0, 0.487])
    x = home + np.column_stack(
        [0.05 * np.sin(0.5 * t), 0.15 * np.sin(2 * np.pi * t / 6), 0.05 * np.sin(2 * np.pi * t / 4)]
    )
    rec = folder / "rec.csv"
    lines = ["t,x_Hd_x,x_Hd_y,x_Hd_z"]
    lines += [f"{a:.6f}," + ",".join(f"{v:.9g}" for v in row) for a, row in zip(t, x, strict=True)]
    rec.write_text("\n".join(lines) + "\n")
    return run_scenario(replay_scenario(rec)), folder


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal, NaN where the other is NaN (the fixed lane has no estimate)."""
    return a.shape == b.shape and bool(np.all((a == b) | (np.isnan(a) & np.isnan(b))))


def test_parquet_is_5x_smaller_than_csv_and_loads_back_equal(replay_50s) -> None:  # type: ignore[no-untyped-def]
    run, folder = replay_50s
    csv_path = write_telemetry(run, folder / "csv", "csv")
    pq_path = write_telemetry(run, folder / "pq", "parquet")
    assert csv_path is not None and pq_path is not None
    n_csv, n_pq = csv_path.stat().st_size, pq_path.stat().st_size
    print(f"50 s Panda replay: CSV {n_csv / 1e6:.1f} MB, Parquet {n_pq / 1e6:.1f} MB, "
          f"ratio {n_csv / n_pq:.1f}")  # fmt: skip
    assert n_pq * 5 <= n_csv
    header, data = run.columns()
    h_pq, d_pq = read_telemetry(pq_path)
    assert h_pq == header
    assert data.shape[0] >= 49_000
    # the values written: t exact, signals as float32, flags as integers
    t_cols = [j for j, n in enumerate(header) if n.endswith(".t")]
    assert _same(d_pq[:, t_cols], data[:, t_cols])
    sig = [j for j, n in enumerate(header) if not n.endswith((".t", ".flags", ".sim_warnings"))]
    assert _same(d_pq[:, sig], data[:, sig].astype(np.float32).astype(float))
    flags = [j for j, n in enumerate(header) if n.endswith((".flags", ".sim_warnings"))]
    assert _same(d_pq[:, flags], data[:, flags])
    # and the CSV's values (9 significant digits) agree to float32 precision
    h_csv, d_csv = read_telemetry(csv_path)
    assert h_csv == header
    finite = np.isfinite(d_csv)
    assert _same(np.isnan(d_csv), np.isnan(d_pq))
    np.testing.assert_allclose(d_pq[finite], d_csv[finite], rtol=2e-7, atol=1e-30)


def test_every_n_thins_the_rows_and_none_writes_nothing(tmp_path) -> None:  # type: ignore[no-untyped-def]
    run = run_scenario(load_scenario(SCENARIOS / "paper_time_varying.toml", ["duration=1"]))
    header, full = run.columns()
    path = write_telemetry(run, tmp_path, "parquet", every=10)
    assert path is not None
    _h, thin = read_telemetry(path)
    assert thin.shape[0] == -(-full.shape[0] // 10)
    np.testing.assert_array_equal(thin[:, header.index("fixed.t")], full[::10, 0])
    assert write_telemetry(run, tmp_path / "none", "none") is None
    assert not (tmp_path / "none").exists()
    summary = run.write(tmp_path / "run", telemetry="csv", every=5)
    assert summary["telemetry"] == "telemetry.csv"
    _h, rows = read_telemetry(tmp_path / "run" / "telemetry.csv")
    assert rows.shape[0] == -(-full.shape[0] // 5)
    with pytest.raises(ConfigError, match="telemetry: one of csv, parquet, none"):
        write_telemetry(run, tmp_path, "hdf5")
    with pytest.raises(ConfigError, match="every: a whole number"):
        write_telemetry(run, tmp_path, "csv", every=0)
