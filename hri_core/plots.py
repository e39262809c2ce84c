"""Figures of a run, mirroring the paper's Figs. 4-7: position (x, x̂_Hd and target
x_Hd vs time) and human force vs time, both lanes on each figure; plus the inner loop
(impedance error w, θ̂_j, joint torques). Headless (matplotlib Agg)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

if TYPE_CHECKING:
    from .telemetry import RunResult

COLORS = {"fixed": "tab:blue", "intent": "tab:orange"}
LABELS = {"fixed": "fixed-rest impedance", "intent": "intention estimation"}


def force_label(force_unit: str, axis: str, n_axes: int) -> str:
    """y-label of one human-force axis: "torque f [N·m]" on the 1-DOF wrist (the axis is
    an angle, the force a torque), "f_x [N]" on a Cartesian axis."""
    if n_axes == 1:
        return f"{'torque' if force_unit == 'N·m' else 'force'} f [{force_unit}]"
    return f"f_{axis} [{force_unit}]"


def estimate_caption(run: RunResult) -> str:
    """What x̂_Hd on the position figure is, and where it ended against the target."""
    tel = run.lanes.get("intent")
    if tel is None or tel.t.size == 0:
        return ""
    pu = tel.position_unit
    end = ", ".join(
        f"{a}: x̂_Hd {xh:.3g} vs x_Hd {xt:.3g} {pu}"
        for a, xh, xt in zip(tel.axis_names, tel["x_hat"][-1], tel["x_Hd"][-1], strict=False)
    )
    head = f"At the end ({end}). "
    if run.meta.get("estimator_centers") == "paper":
        return head + (
            "Why x̂_Hd need not settle on x_Hd: with the paper's centres (all μ_k = 0) the RBF "
            "network collapses to one basis function repeated p times, so x̂_Hd = Σ_k w_k·s(r) "
            "with r = (f, x, ẋ): a force integrator (its rate ∝ f) whose value also moves with "
            "x, not an estimate of the position x_Hd. The handle x reaches x_Hd because f "
            "drives x̂_Hd until f ≈ 0; where x̂_Hd then sits depends on x and the force history."
        )
    return head + (
        "x̂_Hd = Ŵᵀ S(r) is the RBF network's output from f, x, ẋ (eq. 11-18), "
        "not a measurement of x_Hd."
    )


def plot_run(run: RunResult, out: Path) -> list[Path]:
    lanes = run.lanes
    first = next(iter(lanes.values()))
    nh = first.layout.nh
    ax_names = first.axis_names
    fu, pu = first.force_unit, first.position_unit
    paths: list[Path] = []

    fig, axes = plt.subplots(nh, 1, figsize=(9, 2.8 * nh + 0.8), sharex=True, squeeze=False)
    for i in range(nh):
        ax = axes[i, 0]
        ax.plot(first.t, first["x_Hd"][:, i], "k--", lw=1.2, label="intended x_Hd (target)")
        for name, tel in lanes.items():
            ax.plot(
                tel.t,
                tel["x"][:, i],
                color=COLORS.get(name),
                lw=1.6,
                label=f"x, {LABELS.get(name, name)}",
            )
        if "intent" in lanes:
            tel = lanes["intent"]
            ax.plot(
                tel.t,
                tel["x_hat"][:, i],
                color="tab:green",
                lw=1.0,
                alpha=0.9,
                label="estimated x̂_Hd",
            )
        ax.set_ylabel(f"{ax_names[i]} [{pu}]")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="best", fontsize=8)
    axes[0, 0].set_title(f"{run.scenario}: handle position (cf. paper Figs. 4, 6)")
    axes[-1, 0].set_xlabel("time [s]")
    note = estimate_caption(run)
    fig.tight_layout(rect=(0, 0.11 if note else 0, 1, 1))
    if note:
        fig.text(0.01, 0.01, note, fontsize=7.5, va="bottom", ha="left", wrap=True, color="0.25")
    paths.append(out / "position.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(
        nh + (1 if nh > 1 else 0), 1, figsize=(9, 2.6 * (nh + 1) + 0.4), sharex=True, squeeze=False
    )
    for i in range(nh):
        ax = axes[i, 0]
        for name, tel in lanes.items():
            ax.plot(
                tel.t, tel["f"][:, i], color=COLORS.get(name), lw=1.4, label=LABELS.get(name, name)
            )
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_ylabel(force_label(fu, ax_names[i], nh))
        ax.grid(alpha=0.3)
    if nh > 1:
        ax = axes[nh, 0]
        for name, tel in lanes.items():
            ax.plot(tel.t, (tel["f"] ** 2).sum(axis=1) ** 0.5, color=COLORS.get(name), lw=1.4)
        ax.set_ylabel(f"‖f‖ [{fu}]")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="best", fontsize=8)
    axes[0, 0].set_title(
        f"{run.scenario}: human {'torque' if fu == 'N·m' else 'force'} (cf. paper Figs. 5, 7)"
    )
    axes[-1, 0].set_xlabel("time [s]")
    fig.tight_layout()
    paths.append(out / "force.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for name, tel in lanes.items():
        w = tel.w()
        axes[0].plot(
            tel.t,
            (w**2).sum(axis=1) ** 0.5,
            color=COLORS.get(name),
            lw=1.0,
            label=LABELS.get(name, name),
        )
        axes[2].plot(tel.t, tel["tau"], color=COLORS.get(name), lw=0.8)
    for name, tel in lanes.items():
        for j in range(4):
            axes[1].plot(
                tel.t,
                tel["theta"][:, j],
                color=COLORS.get(name),
                lw=1.0,
                ls=("-", "--", ":", "-.")[j],
            )
    axes[0].set_ylabel(f"‖w‖ [{fu}]")
    axes[0].set_title("inner loop: impedance error w, θ̂_j (29) (—,--,:,-. = j 1..4), τ")
    axes[0].legend(fontsize=8)
    axes[1].set_ylabel("θ̂_j")
    axes[2].set_ylabel("τ [N·m]")
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(out / "inner_loop.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths
