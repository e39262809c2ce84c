"""``DIR/report.html``: one self-contained page (inline SVG, inline CSS, no script, no
asset from anywhere) that opens offline.

It shows a summary per lane (median and percentiles), the distributions of the force and
work ratios (each lane over the reference lane of the same run), a map of the peak-force
ratio over a 2-D grid (a line over a 1-D one) with the chattering or diverged runs masked,
the worst runs, each with the one command that reruns it (its scenario is written to
``DIR/scenarios/<run>.toml``), and the study file itself.
"""

from __future__ import annotations

import html
import io
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import atomic_write_text
from .spec import Study, run_id

SUMMARY_METRICS = (
    ("peak_abs_force", "peak |f|"),
    ("rms_force", "RMS f"),
    ("human_work", "human work [J]"),
    ("tracking_rmse", "tracking RMSE"),
    ("estimation_rmse", "estimation RMSE"),
    ("impedance_error_rms", "impedance error RMS"),
    ("tau_total_variation_per_s", "Σ|Δτ| per s"),
    ("tremor_transmission", "tremor transmission (steadiness)"),
    ("overshoot", "overshoot"),
    ("settling_error", "settling error"),
    ("precision_error", "precision error"),
    ("rms_jerk", "RMS jerk"),
)
PERCENTILES = (5, 25, 50, 75, 95)


def stability(row: dict[str, Any]) -> str:
    """``"ok"``, ``"chatter"``, ``"diverged"`` or ``"error"`` for one (run, lane) row,
    from the verdict columns of :func:`hri_core.metrics.stability` (diverged: the safety
    layer or the simulator stepped in; chatter: torque total variation over 3x the
    reference lane's)."""
    if row.get("status") != "ok":
        return "error"
    if row.get("diverged"):
        return "diverged"
    if row.get("chatter"):
        return "chatter"
    return "ok"


def _num(v: Any) -> float | None:
    if isinstance(v, bool) or not isinstance(v, int | float):
        return None
    return float(v) if math.isfinite(v) else None


def _fmt(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        return f"{v:.4g}"
    return html.escape(str(v))


def _svg(fig: Any) -> str:
    buf = io.StringIO()
    fig.savefig(buf, format="svg", bbox_inches="tight", metadata={"Date": None})
    import matplotlib.pyplot as plt

    plt.close(fig)
    text = buf.getvalue()
    return text[text.index("<svg") :]


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams["svg.hashsalt"] = "hri-study"  # the same ids in every report
    plt.rcParams["svg.fonttype"] = "path"  # glyphs as paths: no font needed to view it
    return plt


class _Report:
    def __init__(self, study: Study, rows: list[dict[str, Any]], shown_out: str) -> None:
        self.study = study
        self.rows = rows
        self.shown_out = shown_out
        self.ref = study.reference_lane
        self.others = [ln for ln in study.lanes if ln != self.ref] if self.ref else []
        for r in rows:
            r["_stability"] = stability(r)

    def lane_rows(self, lane: str) -> list[dict[str, Any]]:
        return [r for r in self.rows if r["lane"] == lane]

    # -- sections -----------------------------------------------------------------------
    def summary(self) -> str:
        keys = list(SUMMARY_METRICS)
        if self.ref:
            keys += [
                (f"peak_abs_force_over_{self.ref}", f"peak |f| / {self.ref}"),
                (f"human_work_over_{self.ref}", f"work / {self.ref}"),
            ]
        head = "".join(f"<th>p{p}</th>" for p in PERCENTILES)
        out = []
        for lane in self.study.lanes:
            rs = self.lane_rows(lane)
            counts: dict[str, int] = {}
            for r in rs:
                counts[r["_stability"]] = counts.get(r["_stability"], 0) + 1
            tally = ", ".join(f"{v} {k}" for k, v in sorted(counts.items()))
            body = []
            for key, label in keys:
                vals = np.array([v for r in rs if (v := _num(r.get(key))) is not None])
                if not vals.size:
                    continue
                qs = np.percentile(vals, PERCENTILES)
                cells = "".join(f"<td>{q:.4g}</td>" for q in qs)
                body.append(f"<tr><th>{html.escape(label)}</th>{cells}<td>{vals.size}</td></tr>")
            out.append(
                f"<h3>lane <code>{html.escape(lane)}</code> <small>({tally})</small></h3>"
                f"<table><tr><th>metric</th>{head}<th>n</th></tr>{''.join(body)}</table>"
            )
        return "".join(out)

    def distributions(self) -> str:
        plt = _plt()
        from matplotlib.ticker import NullFormatter

        if not self.ref or not self.others:
            return "<p>No reference lane: no ratios to show.</p>"
        keys = [("peak_abs_force", "peak |f|"), ("human_work", "human work")]
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.4))
        for ax, (key, label) in zip(axes, keys, strict=True):
            col = f"{key}_over_{self.ref}"
            drawn = False
            for lane in self.others:
                vals = np.array(
                    [v for r in self.lane_rows(lane) if (v := _num(r.get(col))) is not None]
                )
                vals = vals[vals > 0]
                if not vals.size:
                    continue
                lo, hi = vals.min(), vals.max()
                if hi > lo:
                    bins = np.geomspace(lo, hi, min(40, max(5, vals.size // 3)) + 1)
                else:
                    bins = np.array([lo / 1.1, hi * 1.1])
                ax.hist(vals, bins=bins, histtype="step", linewidth=1.6, label=lane)
                ax.set_xscale("log")
                ax.xaxis.set_minor_formatter(NullFormatter())
                drawn = True
            ax.axvline(1.0, color="0.5", linestyle=":", linewidth=1)
            ax.set_xlabel(f"{label}: lane / {self.ref} (same run)")
            ax.set_ylabel("runs")
            if drawn:
                ax.legend(fontsize=8)
        fig.tight_layout()
        return _svg(fig)

    def grid_map(self) -> str:
        grid = self.study.grid
        if not grid:
            return "<p>This study has no grid.</p>"
        plt = _plt()
        keys = list(grid)
        lanes = self.others or list(self.study.lanes)
        col = f"peak_abs_force_over_{self.ref}" if self.others else "peak_abs_force"
        what = f"peak |f| / {self.ref}" if self.others else "peak |f|"
        # cells: (lane, index of key 0[, index of key 1]) → values, unstable?
        cells: dict[tuple[Any, ...], list[float]] = {}
        bad: set[tuple[Any, ...]] = set()
        for r in self.rows:
            if r["lane"] not in lanes or r.get("grid_point") is None:
                continue
            idx = self.study.grid_indices(int(r["grid_point"]))[:2]
            cell = (r["lane"], *idx)
            v = _num(r.get(col))
            if v is not None:
                cells.setdefault(cell, []).append(v)
            if r["_stability"] != "ok":
                bad.add(cell)
        labels = [[_fmt(v) for v in grid[k]] for k in keys[:2]]
        if len(keys) == 1:
            fig, ax = plt.subplots(figsize=(7, 3.6))
            x = np.arange(len(grid[keys[0]]))
            for lane in lanes:
                med = [np.median(cells[(lane, i)]) if (lane, i) in cells else np.nan for i in x]
                ax.plot(x, med, marker="o", label=lane)
                xb = [i for i in x if (lane, i) in bad]
                ax.plot(xb, [med[i] for i in xb], "x", color="crimson", markersize=10)
            ax.set_xticks(x, labels[0], rotation=45, fontsize=8)
            ax.set_xlabel(keys[0])
            ax.set_ylabel(f"median {what}")
            ax.set_yscale("log")
            ax.legend(fontsize=8, title="× chatter / diverged", title_fontsize=8)
            fig.tight_layout()
            return _svg(fig)
        nx, ny = len(grid[keys[0]]), len(grid[keys[1]])
        from matplotlib.colors import LogNorm

        fig, axes = plt.subplots(1, len(lanes), figsize=(5.2 * len(lanes), 4.2), squeeze=False)
        # one colour scale for every lane, from the cells that are drawn
        drawn = [
            float(np.median(v))
            for c, v in cells.items()
            if c not in bad and v and float(np.median(v)) > 0
        ]
        norm = LogNorm(min(drawn), max(drawn)) if drawn and max(drawn) > min(drawn) else None
        for ax, lane in zip(axes[0], lanes, strict=True):
            z = np.full((ny, nx), np.nan)
            for i in range(nx):
                for j in range(ny):
                    if (lane, i, j) in cells:
                        z[j, i] = np.median(cells[(lane, i, j)])
            mask = np.zeros_like(z, dtype=bool)
            for i in range(nx):
                for j in range(ny):
                    mask[j, i] = (lane, i, j) in bad
            shown = np.ma.array(z, mask=mask | ~np.isfinite(z))
            cmap = plt.get_cmap("viridis").with_extremes(bad="0.85")
            im = ax.pcolormesh(np.arange(nx + 1), np.arange(ny + 1), shown, cmap=cmap, norm=norm)
            for i in range(nx):
                for j in range(ny):
                    if mask[j, i]:
                        ax.add_patch(
                            plt.Rectangle((i, j), 1, 1, fill=False, hatch="xx", color="crimson")
                        )
            ax.set_xticks(np.arange(nx) + 0.5, labels[0], rotation=45, fontsize=8)
            ax.set_yticks(np.arange(ny) + 0.5, labels[1], fontsize=8)
            ax.set_xlabel(keys[0])
            ax.set_ylabel(keys[1])
            ax.set_title(f"lane {lane}: median {what}", fontsize=10)
            fig.colorbar(im, ax=ax)
        fig.tight_layout()
        return _svg(fig)

    def worst(self, folder: Path) -> str:
        n = self.study.spec.worst
        lanes = self.others or list(self.study.lanes)
        col = f"peak_abs_force_over_{self.ref}" if self.others else "peak_abs_force"
        cand = [r for r in self.rows if r["lane"] in lanes]

        def key(r: dict[str, Any]) -> tuple[int, float]:
            v = _num(r.get(col))
            return (0 if r["_stability"] != "ok" else 1, -(v if v is not None else math.inf))

        cand.sort(key=key)
        picked: list[dict[str, Any]] = []
        seen: set[int] = set()
        for r in cand:
            if len(picked) >= n:
                break
            if r["run"] in seen:
                continue
            seen.add(r["run"])
            picked.append(r)
        if not picked:
            return "<p>No runs.</p>"
        params = [k for k in picked[0] if k in _param_columns(self.study, picked[0])]
        head = "".join(f"<th>{html.escape(p)}</th>" for p in params)
        lines = []
        for r in picked:
            rid = run_id(int(r["run"]))
            path = folder / "scenarios" / f"{rid}.toml"
            atomic_write_text(path, self.study.scenario_toml(self.study.run(int(r["run"]))))
            cmd = f"hri run {self.shown_out}/scenarios/{rid}.toml"
            cells = "".join(f"<td>{_fmt(r.get(p))}</td>" for p in params)
            lines.append(
                f"<tr><td>{rid}</td><td>{html.escape(r['lane'])}</td>{cells}"
                f"<td class='{r['_stability']}'>{r['_stability']}</td>"
                f"<td>{_fmt(_num(r.get(col)))}</td><td><code>{html.escape(cmd)}</code></td></tr>"
            )
        return (
            f"<table><tr><th>run</th><th>lane</th>{head}<th>stability</th>"
            f"<th>{html.escape(col)}</th><th>reproduce</th></tr>{''.join(lines)}</table>"
        )


def _param_columns(study: Study, row: dict[str, Any]) -> set[str]:
    run = study.run(int(row["run"]))
    return set(run.params) | ({"behaviour"} if study.population else set())


CSS = """
body{font-family:system-ui,sans-serif;margin:1.5em auto;max-width:1150px;color:#222}
table{border-collapse:collapse;margin:.5em 0 1em;font-size:13px}
th,td{border:1px solid #ccc;padding:2px 7px;text-align:right}
th{background:#f3f3f3} td code{font-size:12px;white-space:nowrap}
td.ok{color:#161} td.chatter,td.diverged,td.error,td.unstable{color:#b00;font-weight:bold}
pre{background:#f7f7f7;border:1px solid #ddd;padding:.8em;overflow:auto;font-size:12px}
svg{max-width:100%;height:auto} h2{border-bottom:1px solid #ddd;margin-top:1.6em}
"""


def write_report(
    study: Study, table: Any, folder: str | Path, shown_out: str | None = None
) -> Path:
    """Write ``folder/report.html`` (and the worst runs' scenario files) from the
    study's results ``table`` (a ``pyarrow.Table``); returns the report's path.
    ``shown_out`` is how the commands name the folder (default: as given)."""
    folder = Path(folder)
    rows = table.to_pylist()
    rep = _Report(study, rows, shown_out or str(folder))
    runs = len({r["run"] for r in rows})
    errors = len({r["run"] for r in rows if r.get("status") != "ok"})
    grid = ", ".join(f"{html.escape(k)} ({len(v)})" for k, v in study.grid.items())
    pop = study.population
    facts = [
        f"{runs} of {study.n_runs} runs done ({errors} with an error)",
        f"base scenario <code>{html.escape(study.base.name)}</code>",
        f"lanes: {', '.join(html.escape(ln) for ln in study.lanes)}"
        + (
            f"; ratios over <code>{html.escape(study.reference_lane)}</code>"
            if study.reference_lane
            else ""
        ),
        f"grid: {grid}" if grid else "no grid",
        (
            f"population <code>{html.escape(pop.name)}</code>: {pop.spec.n} subjects, "
            f"seed {pop.spec.seed}"
        )
        if pop
        else "no population",
        "tables: <code>results.parquet</code>, <code>results.csv</code> (one row per run and lane)",
    ]
    page = f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8">
<title>study {html.escape(study.name)}</title><style>{CSS}</style></head>
<body>
<h1>Study <code>{html.escape(study.name)}</code></h1>
<p>{html.escape(study.spec.description)}</p>
<ul>{"".join(f"<li>{f}</li>" for f in facts)}</ul>
<h2 id="summary">Summary per lane</h2>
<p>Percentiles over the runs (SI units; force in the plant's unit, N·m for the wrist).</p>
{rep.summary()}
<h2 id="ratios">Force and work ratios</h2>
<p>Each lane over the reference lane of the same run (below 1: the human works less).</p>
<figure id="fig-ratios">{rep.distributions()}</figure>
<h2 id="map">Peak-force ratio over the grid</h2>
<p>Median over the runs of each cell; hatched: a run in the cell chattered or diverged.</p>
<figure id="fig-map">{rep.grid_map()}</figure>
<h2 id="worst">Worst runs</h2>
<p>Chattering and diverged runs first, then by ratio. Each command reruns the whole run
(every lane) from its own scenario file.</p>
{rep.worst(folder)}
<h2 id="study">The study file</h2>
<pre>{html.escape(study.text, quote=False)}</pre>
</body></html>
"""
    path = folder / "report.html"
    atomic_write_text(path, page)
    return path
