"""What a study worker does with one run: build the scenario from plain data, run it on
the worker's cached plants, and turn its summary into table rows (one per lane).

Imported by every engine's worker processes; imports neither ray nor the pool."""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import HriError
from ..plants.cache import PlantCache
from ..safety import FLAG_NAMES

# the per-run metrics of a lane that are ratios to the reference lane's
RATIO_METRICS = ("peak_abs_force", "rms_force", "human_work", "tau_total_variation_per_s")
# the verdict of metrics.stability that become columns (True/False)
STABILITY_COLUMNS = ("stable", "diverged", "chatter")
LONGEST_FLATTENED_LIST = 16  # longer list metrics are left out of the table


@dataclass(frozen=True)
class RunTask:
    """Everything a worker needs for one run (plain data, picklable)."""

    index: int
    run_id: str
    scenario: dict[str, Any]  # the whole scenario table
    base_dir: str
    lanes: tuple[str, ...]
    reference_lane: str | None
    telemetry: bool = False


@dataclass(frozen=True)
class RunOutcome:
    """One row per lane (metric columns only; the study adds its parameters), and the
    run's telemetry as Parquet bytes when asked for."""

    index: int
    rows: list[dict[str, Any]]
    telemetry: bytes | None = None


def flatten_metrics(metrics: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Scalars as they are; nested tables as ``a.b``; short lists of numbers as
    ``a.0``, ``a.1`` ...; anything else is left out. Non-finite floats become None."""
    out: dict[str, Any] = {}
    for k, v in metrics.items():
        name = prefix + k
        if isinstance(v, dict):
            out.update(flatten_metrics(v, name + "."))
        elif isinstance(v, list | tuple):
            if len(v) <= LONGEST_FLATTENED_LIST and all(
                x is None or (isinstance(x, int | float) and not isinstance(x, bool)) for x in v
            ):
                for i, x in enumerate(v):
                    out[f"{name}.{i}"] = _finite(x)
        elif v is None or isinstance(v, bool | int | str):
            out[name] = v
        elif isinstance(v, float):
            out[name] = _finite(v)
    return out


def _finite(v: Any) -> Any:
    return None if isinstance(v, float) and not math.isfinite(v) else v


def lane_rows(summary: dict[str, Any], lanes: tuple[str, ...], ref: str | None) -> list[dict]:
    """The table rows of a run's ``summary()``: one per lane, every metric flattened,
    every flag counted (0 when absent, so every row has the same columns), the lane's
    stability verdict (:func:`hri_core.metrics.stability`, against the reference lane)
    and, for lanes other than the reference, each of :data:`RATIO_METRICS` over the
    reference lane's."""
    from ..metrics import stability

    rows = []
    per_lane = summary["lanes"]
    ref_m = per_lane.get(ref) if ref is not None else None
    for name in lanes:
        m = dict(per_lane[name])
        m["flags"] = {f: int(m.get("flags", {}).get(f, 0)) for f in FLAG_NAMES.values()}
        row: dict[str, Any] = {"lane": name, "status": "ok"}
        row.update(flatten_metrics(m))
        verdict = stability(per_lane[name], ref_m if name != ref else None)
        row.update({k: bool(verdict[k]) for k in STABILITY_COLUMNS})
        if ref_m is not None and name != ref:
            for key in RATIO_METRICS:
                a, b = m.get(key), ref_m.get(key)
                ok = isinstance(a, int | float) and isinstance(b, int | float) and b != 0
                row[f"{key}_over_{ref}"] = _finite(a / b) if ok else None
        rows.append(row)
    return rows


def error_rows(lanes: tuple[str, ...], message: str) -> list[dict[str, Any]]:
    return [{"lane": name, "status": "error", "error": message} for name in lanes]


class Worker:
    """One per worker process: a plant cache that outlives the runs."""

    def __init__(self) -> None:
        self.plants = PlantCache()
        self.runs = 0

    def warm_up(self, task: RunTask) -> None:
        """Load the compiled kernels (numba's disk cache) and the task's plant model with
        a few steps of its scenario: a process forked afterwards starts ready to run."""
        from ..run import run_scenario
        from ..scenario import Scenario

        data = {**task.scenario, "duration": 5 * float(task.scenario.get("dt", 1e-3))}
        try:
            sc = Scenario.from_dict(data, Path(task.base_dir))
            run_scenario(sc, lanes=list(task.lanes), plants=self.plants).summary()
        except (HriError, ValueError, FloatingPointError):
            pass  # the run itself will report it

    def execute(self, task: RunTask) -> RunOutcome:
        from ..run import run_scenario
        from ..scenario import Scenario

        self.runs += 1
        try:
            sc = Scenario.from_dict(task.scenario, Path(task.base_dir))
            result = run_scenario(sc, lanes=list(task.lanes), plants=self.plants)
            summary = result.summary()
            rows = lane_rows(summary, task.lanes, task.reference_lane)
        except (HriError, ValueError, FloatingPointError) as exc:
            msg = " ".join(str(exc).split()) or type(exc).__name__
            return RunOutcome(task.index, error_rows(task.lanes, msg))
        tel = telemetry_parquet(result, task.lanes) if task.telemetry else None
        return RunOutcome(task.index, rows, tel)


def telemetry_parquet(result: Any, lanes: tuple[str, ...]) -> bytes:
    """The run's telemetry (the selected lanes side by side, ``lane.column``) as one
    Parquet file's bytes."""
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    cols: dict[str, Any] = {}
    for name in lanes:
        header, rows = result.lanes[name].to_columns(prefix=f"{name}.")
        for j, h in enumerate(header):
            cols[h] = np.ascontiguousarray(rows[:, j])
    buf = io.BytesIO()
    pq.write_table(pa.table(cols), buf, compression="zstd")
    return buf.getvalue()
