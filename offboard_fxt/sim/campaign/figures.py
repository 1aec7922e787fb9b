"""PNG figures of a finished campaign: box plots per metric, the settling-time CDF and, for
``ic_spread`` campaigns, settling time against initial error."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from offboard_fxt.sim.campaign.report import SUMMARY_METRICS, CampaignResult


def _save(fig, path: Path) -> str:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)


def write_figures(result: CampaignResult, out: Path) -> dict[str, str]:
    """Write the campaign's PNG figures into ``out``; returns {name: path}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = {}
    ctrls = result.controllers
    metrics = list(SUMMARY_METRICS)
    ncol = 4
    nrow = math.ceil(len(metrics) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.4 * nrow), squeeze=False)
    for ax, m in zip(axes.flat, metrics, strict=False):
        data = []
        for c in ctrls:
            v = [r.get(m) for r in result.rows if r["controller"] == c]
            data.append([x for x in v if x is not None and math.isfinite(x)])
        ax.boxplot([d if d else [np.nan] for d in data], tick_labels=ctrls, whis=(0, 100))
        for i, c in enumerate(ctrls):
            n_all = sum(1 for r in result.rows if r["controller"] == c)
            missing = n_all - len(data[i])
            if missing:  # runs without a value (never settled): say so under the box
                ax.annotate(f"n/s {missing}/{n_all}", (i + 1, 0.02), xycoords=("data", "axes fraction"),
                            ha="center", fontsize=7, color="tab:red")
        pos = [x for d in data for x in d if x > 0]
        if pos and max(pos) / max(min(pos), 1e-300) > 100:
            ax.set_yscale("log")
        ax.set_title(f"{m} [{SUMMARY_METRICS[m]}]", fontsize=9)
        ax.tick_params(axis="x", labelrotation=30, labelsize=8)
        ax.grid(True, alpha=0.3)
    for ax in list(axes.flat)[len(metrics):]:
        ax.axis("off")
    fig.suptitle(f"Monte Carlo, case {result.spec.case}: whiskers span min..max")
    files["boxplots"] = _save(fig, out / "boxplots.png")

    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for c in ctrls:
        v = [r.get("settle_time_pos_s") for r in result.rows if r["controller"] == c]
        n = len(v)
        fin = np.sort([x for x in v if x is not None])
        if n:
            x = np.r_[0.0, fin, result.spec.duration_s]
            y = np.r_[np.arange(len(fin) + 1) / n, len(fin) / n]
            ax.step(x, y, where="post", label=f"{c} ({len(fin)}/{n} settled)")
    if result.fixed_time_bound_s is not None:
        ax.axvline(result.fixed_time_bound_s, color="k", ls="--", lw=1, label="FxT bound")
    ax.set_xlabel("position settling time (2 cm band) [s]")
    ax.set_ylabel("fraction of runs settled")
    ax.set_xlim(0, result.spec.duration_s)
    ax.set_ylim(0, 1.02)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Empirical CDF of settling time (runs never settled stay below 1)")
    files["settling_cdf"] = _save(fig, out / "settling_cdf.png")

    if result.ic_table:
        fig, ax = plt.subplots(figsize=(6.5, 4.2))
        for c, rows in result.ic_table.items():
            e0 = [r["e0_m"] for r in rows]
            med = [np.nan if r["median_s"] is None else r["median_s"] for r in rows]
            worst = [result.spec.duration_s if r["worst_s"] is None else r["worst_s"] for r in rows]
            best = [np.nan if r["best_s"] is None else r["best_s"] for r in rows]
            line = ax.plot(e0, med, "o-", label=c)[0]
            ax.fill_between(e0, best, worst, color=line.get_color(), alpha=0.15)
        if result.fixed_time_bound_s is not None:
            ax.axhline(result.fixed_time_bound_s, color="k", ls="--", lw=1, label="FxT bound (Thm 6)")
        ax.axhline(result.spec.duration_s, color="grey", ls=":", lw=1, label="end of run")
        ax.set_xscale("log")
        ax.set_xlabel("initial position error |e0| [m]")
        ax.set_ylabel("position settling time [s]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title("Settling time vs initial error (median, band = min..max)")
        files["ic_spread"] = _save(fig, out / "ic_spread.png")
    return files


