"""How the live GUI shows numbers: the one place that decides when a value is zero and
how small a chart's y-range may get (issue #14, item 2).

Floating-point rounding leaves residues such as 5.7e-16 N on a lane at rest, 6.9e-31 J
of work or θ̂ = 8.3e-58. Printed, they read as data, and a chart autoscaled to them draws
a flat line as a force. Below a physically meaningful threshold per unit a value is
shown as 0, and every chart keeps at least a minimum span in its unit around its data, so
noise stays flat and the tick labels differ (uPlot picks round increments for the span).

Thresholds: a force sensor resolves ~1e-3 N at best (Franka's estimate is ~1 N noisy),
so 1e-6 N (N·m) is far below anything measurable; work 1e-9 J; positions 1e-9 m (rad);
adaptive estimates θ̂ and weights 1e-9 (dimensionless here: their units vary by j).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from viser import uplot

ZERO_BELOW: dict[str, float] = {
    "N": 1e-6,
    "N·m": 1e-6,
    "J": 1e-9,
    "m": 1e-9,
    "rad": 1e-9,
    "s": 1e-9,
    "": 1e-9,  # θ̂_j, ‖Ŵ‖: mixed units, shown as plain numbers
}
# the smallest y-span a chart shrinks to, in its unit
MIN_SPAN: dict[str, float] = {
    "N": 2.0,  # [N] 10 % of the 20 N colour scale of the 3D view
    "N·m": 0.05,  # [N·m] 10 % of the wrist's 0.5 N·m scale
    "m": 0.02,  # [m]
    "rad": 0.02,  # [rad] ~1°
    "": 0.02,
}


def threshold(unit: str) -> float:
    return ZERO_BELOW.get(unit, ZERO_BELOW[""])


def shown(v: float, unit: str) -> float:
    """``v`` as displayed: 0 below the unit's threshold (and -0 is 0)."""
    return 0.0 if abs(v) < threshold(unit) else float(v)


def clean(a: np.ndarray, unit: str) -> np.ndarray:
    """:func:`shown` for an array (chart data): residues below the threshold become 0."""
    a = np.asarray(a, dtype=float)
    return np.where(np.abs(a) < threshold(unit), 0.0, a)


def fmt(v: float | None, unit: str, digits: int = 3) -> str:
    """A value with its unit, 3 significant digits, "0" below the threshold, "–" if
    unknown or not finite."""
    if v is None or not math.isfinite(v):
        return "–"
    s = shown(v, unit)
    text = "0" if s == 0.0 else f"{s:.{digits}g}"
    return f"{text} {unit}".rstrip()


def fmt_list(values: Iterable[float], digits: int = 3) -> str:
    """``[a, b, …]`` of plain numbers (θ̂_j, ‖Ŵ‖), 0 below the threshold."""
    return "[" + ", ".join(fmt(float(v), "", digits) for v in values) + "]"


def y_scale(unit: str, center: float = 0.0) -> uplot.Scale:
    """A uPlot y-scale that autoscales to the data but never shows less than
    ``MIN_SPAN[unit]`` around ``center`` (uPlot soft limits, mode 1: the range covers
    [center - span/2, center + span/2] and grows when the data go beyond). Static, so
    it is sent once with the chart and not re-sent with every data update."""
    half = MIN_SPAN.get(unit, MIN_SPAN[""]) / 2
    return {
        "auto": True,
        "range": {
            "min": {"soft": center - half, "mode": 1, "pad": 0.05},
            "max": {"soft": center + half, "mode": 1, "pad": 0.05},
        },
    }


def y_range(series: Iterable[np.ndarray], unit: str, center: float = 0.0) -> tuple[float, float]:
    """The y-range that :func:`y_scale` gives ``series`` (without uPlot's padding and
    rounding): the data's extent joined with the minimum span around ``center``."""
    half = MIN_SPAN.get(unit, MIN_SPAN[""]) / 2
    lo, hi = center - half, center + half
    for s in series:
        a = np.asarray(s, dtype=float)
        a = a[np.isfinite(a)]
        if a.size:
            lo, hi = min(lo, float(a.min())), max(hi, float(a.max()))
    return lo, hi
