"""Telemetry: what a run recorded, per lane and per step, and what it knows about itself.

Everything downstream — metrics, figures, the 3D scene, the live plots, the REST API —
reads telemetry, never controller internals (DESIGN.md, "Data flow").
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
        from .metrics import lane_metrics

        lanes = {
            name: lane_metrics(tel, self.targets, self.target_tolerance)
            for name, tel in self.lanes.items()
        }
        fixed = lanes.get("fixed")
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

    def write(self, out: Path) -> dict[str, Any]:
        """Write ``summary.json``, ``telemetry.csv`` and the figures into ``out``. Each file
        is published atomically (:mod:`hri_core.atomic`): a crash mid-write leaves the
        previous file, or none, under the final name, never a truncated one."""
        from .plots import plot_run

        out.mkdir(parents=True, exist_ok=True)
        summary = self.summary()
        atomic_write_text(out / "summary.json", json.dumps(summary, indent=2, allow_nan=False))
        self.to_csv(out / "telemetry.csv")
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

    def to_csv(self, path: Path) -> None:
        """Both lanes side by side, one row per step: ``fixed.x_0, ..., intent.x_0, ...``."""
        header: list[str] = []
        blocks: list[np.ndarray] = []
        for name, tel in self.lanes.items():
            cols, rows = tel.to_columns(prefix=f"{name}.")
            header += cols
            blocks.append(rows)
        data = np.hstack(blocks)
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
        ]
        names = list(s["lanes"])
        lines = [
            f"scenario: {s['scenario']}",
            f"{'metric':<24}" + "".join(f"{n:>14}" for n in names) + "   unit",
        ]
        for label, key, unit in rows:
            cells = []
            for n in names:
                v = s["lanes"][n].get(key)
                cells.append(f"{'—':>14}" if v is None else f"{v:>14.4g}")
            lines.append(f"{label:<24}" + "".join(cells) + f"   {unit}")
        for key, v in s["ratios"].items():
            if v is not None:
                lines.append(f"{key:<40} {v:.3f}")
        return "\n".join(lines)
