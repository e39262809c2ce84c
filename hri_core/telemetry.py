"""Telemetry: what a run recorded, per lane and per step, and what it knows about itself.

Everything downstream — metrics, figures, the 3D scene, the live plots, the REST API —
reads telemetry, never controller internals (docs/design.md, "Telemetry").
"""

from __future__ import annotations

import csv
import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .atomic import TMP_SUFFIX, atomic_open, atomic_write_text
from .impedance import impedance_error
from .plants.base import PlantInfo
from .safety import FLAG_NAMES
from .telemetry_layout import Layout


@dataclass
class LaneTelemetry:
    """One lane's records: ``rows: (T, layout.width)``; ``imp: (6, nt)`` target gains."""

    name: str
    layout: Layout
    rows: np.ndarray
    dt: float
    imp: np.ndarray
    info: PlantInfo
    axis_names: tuple[str, ...]
    _slices: dict[str, slice] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._slices = self.layout.slices()

    @property
    def force_unit(self) -> str:
        return self.info.force_unit

    @property
    def position_unit(self) -> str:
        return self.info.position_unit

    def __getitem__(self, name: str) -> np.ndarray:
        """``(T, width)`` of one field (``(T,)`` for width-1 scalars t, flags, ...)."""
        col = self.rows[:, self._slices[name]]
        if name in ("t", "flags", "sim_warnings"):
            return col[:, 0]
        return col

    @property
    def t(self) -> np.ndarray:
        return self["t"]

    def w(self) -> np.ndarray:
        """(T, nh) impedance error w = M_d ë + C_d ė + G_d e - f on the human axes
        (Section IV), with ë from the simulator's handle acceleration and the true force."""
        nh = self.layout.nh
        gains = self.imp[:, :nh]
        e = self["x"] - self["x_d"]
        e_dot = self["xd"] - self["xd_d"]
        e_ddot = self["xdd"] - self["xdd_d"]
        return impedance_error(gains, e, e_dot, e_ddot, self["f"])

    def flag_counts(self) -> dict[str, int]:
        flags = self["flags"].astype(np.int64)
        return {
            name: int(np.count_nonzero(flags & bit))
            for bit, name in FLAG_NAMES.items()
            if np.any(flags & bit)
        }

    def to_columns(self, prefix: str = "") -> tuple[list[str], np.ndarray]:
        return [prefix + c for c in self.layout.columns(self.axis_names)], self.rows


@dataclass
class RunResult:
    """A two-lane run: ``lanes["fixed"]``, ``lanes["intent"]`` fed the same x_Hd(t)."""

    scenario: str
    lanes: dict[str, LaneTelemetry]
    targets: list[tuple[float, tuple[float, ...]]]
    target_tolerance: float
    meta: dict[str, Any] = field(default_factory=dict)
    reference: dict[str, Any] | None = None  # model-based loop's figures, when asked for

    def summary(self) -> dict[str, Any]:
        """The ``summary.json`` document (schema in issue #2; SI units)."""
        from .metrics import lane_metrics, stability

        lanes = {
            name: lane_metrics(tel, self.targets, self.target_tolerance)
            for name, tel in self.lanes.items()
        }
        fixed = lanes.get("fixed")
        for name, m in lanes.items():  # chatter/divergence verdict, against the fixed lane
            m["stability"] = stability(m, fixed if name != "fixed" else None)
        ratios: dict[str, float | None] = {}
        if fixed:  # every other lane against the fixed-rest baseline
            for name, m in lanes.items():
                if name == "fixed":
                    continue
                for key in ("peak_abs_force", "rms_force", "human_work"):
                    a, b = m[key], fixed[key]
                    ratios[f"{key}_{name}_over_fixed"] = a / b if b else None
        first = next(iter(self.lanes.values()))
        return {
            "scenario": self.scenario,
            "units": {
                "force": first.force_unit,
                "position": first.position_unit,
                "time": "s",
                "work": "J",
            },
            "lanes": lanes,
            "ratios": ratios,
            "impedance_error_over_rms_force": {
                name: (m["impedance_error_rms"] / m["rms_force"]) if m["rms_force"] else None
                for name, m in lanes.items()
            },
            **({"model_based_reference": self.reference} if self.reference else {}),
            "meta": self.meta,
        }

    def write(self, out: Path, telemetry: str = "csv", every: int = 1) -> dict[str, Any]:
        """Write ``summary.json``, the telemetry (``telemetry.csv``, ``telemetry.parquet``
        or none, every ``every``-th step: :func:`write_telemetry`) and the figures into
        ``out``. Each file is published atomically (:mod:`hri_core.atomic`): a crash
        mid-write leaves the previous file, or none, under the final name, never a
        truncated one."""
        from .plots import plot_run

        out.mkdir(parents=True, exist_ok=True)
        summary = self.summary()
        atomic_write_text(out / "summary.json", json.dumps(summary, indent=2, allow_nan=False))
        written = write_telemetry(self, out, telemetry, every)
        summary["telemetry"] = written.name if written is not None else None
        # the figures are drawn in a temporary folder beside them, then renamed into place
        with tempfile.TemporaryDirectory(prefix=".figures-", suffix=TMP_SUFFIX, dir=out) as tmp:
            figures = plot_run(self, Path(tmp))
            for p in figures:
                with p.open("rb") as fh:
                    os.fsync(fh.fileno())
                os.replace(p, out / p.name)
        summary["figures"] = [str(p.name) for p in figures]
        atomic_write_text(out / "summary.json", json.dumps(summary, indent=2, allow_nan=False))
        return summary

    def columns(self, every: int = 1) -> tuple[list[str], np.ndarray]:
        """Both lanes side by side, one row per ``every``-th step: the header
        (``fixed.x_0, ..., intent.x_0, ...``) and the (rows, columns) values."""
        header: list[str] = []
        blocks: list[np.ndarray] = []
        for name, tel in self.lanes.items():
            cols, rows = tel.to_columns(prefix=f"{name}.")
            header += cols
            blocks.append(rows[::every])
        return header, np.hstack(blocks)

    def to_csv(self, path: Path, every: int = 1) -> None:
        """Both lanes side by side (:meth:`columns`), as CSV with 9 significant digits,
        published atomically."""
        header, data = self.columns(every)
        with atomic_open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            for row in data:
                w.writerow([f"{v:.9g}" for v in row])

    def table(self) -> str:
        """A plain-text metrics table for the terminal."""
        s = self.summary()
        unit_f = s["units"]["force"]
        unit_x = s["units"]["position"]
        rows = [
            ("peak |f|", "peak_abs_force", unit_f),
            ("RMS f", "rms_force", unit_f),
            ("human work ∫|f·ẋ|dt", "human_work", "J"),
            ("estimation RMSE", "estimation_rmse", unit_x),
            ("tracking RMSE", "tracking_rmse", unit_x),
            ("time to target", "time_to_target_s", "s"),
            ("impedance error RMS", "impedance_error_rms", unit_f),
            # the other side of the trade-off (metrics.py: formulas and sources)
            ("tremor transmission", "tremor_transmission", "-"),
            ("overshoot", "overshoot", unit_x),
            ("settling error", "settling_error", unit_x),
            ("RMS jerk", "rms_jerk", f"{unit_x}/s³"),
        ]
        names = list(s["lanes"])
        w = max(14, *(len(n) + 2 for n in names))  # [chars] one column per lane
        lines = [
            f"scenario: {s['scenario']}",
            f"{'metric':<24}" + "".join(f"{n:>{w}}" for n in names) + "   unit",
        ]
        for label, key, unit in rows:
            cells = []
            for n in names:
                v = s["lanes"][n].get(key)
                cells.append(f"{'—':>{w}}" if v is None else f"{v:>{w}.4g}")
            lines.append(f"{label:<24}" + "".join(cells) + f"   {unit}")
        stable = ["yes" if s["lanes"][n].get("stability", {}).get("stable", True) else "NO"
                  for n in names]  # fmt: skip
        lines.append(f"{'stable (no chatter)':<24}" + "".join(f"{v:>{w}}" for v in stable) + "   -")
        # each lane's effort against the fixed-rest baseline, in that lane's column
        for label, key in (
            ("peak |f| / fixed", "peak_abs_force"),
            ("RMS f / fixed", "rms_force"),
            ("human work / fixed", "human_work"),
        ):
            vals = [s["ratios"].get(f"{key}_{n}_over_fixed") for n in names]
            if all(v is None for v in vals):
                continue
            ratio_cells = "".join(f"{'—':>{w}}" if v is None else f"{v:>{w}.3f}" for v in vals)
            lines.append(f"{label:<24}{ratio_cells}   ratio")
        return "\n".join(lines)


# ======================================================================================
# telemetry files: CSV for small runs, Parquet for long ones, optionally thinned
# ======================================================================================
TELEMETRY_FORMATS = ("csv", "parquet", "none")


def write_telemetry(run: RunResult, out: Path, fmt: str = "csv", every: int = 1) -> Path | None:
    """Write ``out/telemetry.<fmt>`` (``fmt`` one of :data:`TELEMETRY_FORMATS`; "none"
    writes nothing) with every ``every``-th step (1: all). Returns the file written.

    Parquet holds the same columns, typed: ``t`` as float64 (exact), ``flags`` and
    ``sim_warnings`` as int64, every other signal as float32 (7 significant digits, a
    relative 6e-8: far below the sensor noise and the integrator's own error; the CSV
    prints 9). Stored column by column with byte-stream-split encoding and zstd, a run is
    ~6x smaller than its CSV (tests/test_telemetry_files.py). Published atomically
    (:mod:`hri_core.atomic`)."""
    from .atomic import atomic_path
    from .errors import ConfigError

    if fmt not in TELEMETRY_FORMATS:
        raise ConfigError(f"one of {', '.join(TELEMETRY_FORMATS)}, got {fmt!r}", key="telemetry")
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise ConfigError(f"a whole number of steps >= 1, got {every!r}", key="every")
    if fmt == "none":
        return None
    path = out / f"telemetry.{fmt}"
    with atomic_path(path) as tmp:
        if fmt == "csv":
            run.to_csv(tmp, every)
        else:
            import pyarrow as pa
            import pyarrow.parquet as pq

            header, data = run.columns(every)
            table = pa.table(
                {name: _parquet_column(name, data[:, j]) for j, name in enumerate(header)}
            )
            pq.write_table(table, tmp, compression="zstd", use_dictionary=False,
                           use_byte_stream_split=True)  # fmt: skip
    return path


_EXACT = ("t",)  # float64 in Parquet
_COUNTS = ("flags", "sim_warnings")  # int64 in Parquet


def _parquet_column(name: str, col: np.ndarray) -> np.ndarray:
    """The stored type of one telemetry column (see :func:`write_telemetry`)."""
    base = name.rsplit(".", 1)[-1]
    if base in _EXACT:
        return col
    if base in _COUNTS:
        return col.astype(np.int64)
    return col.astype(np.float32)


def read_telemetry(path: Path) -> tuple[list[str], np.ndarray]:
    """Header and (rows, columns) values, as float64, of a ``telemetry.csv`` or
    ``telemetry.parquet`` written by :func:`write_telemetry`."""
    path = Path(path)
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq

        table = pq.read_table(path)
        cols = [np.asarray(c.to_numpy(), dtype=float) for c in table.columns]
        return list(table.column_names), np.column_stack(cols)
    with path.open(newline="") as fh:
        header = next(csv.reader(fh))
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return header, data
