"""Robustness maps: a metric over one plane of the grid, one panel per controller.

Each cell is the median over the seeds of that vehicle; a cell where any seed diverged is
hatched and marked ``x``. The colour scale is shared by the panels of a figure, so the
controllers compare at a glance.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from offboard_fxt.study.grid import AXES, Plane, StudySpec

MAP_METRICS: dict[str, str] = {
    "rmse_tail_m": "tracking RMSE, second half [m]",
    "settle_s": "settling time into 0.1 m [s] (white: never)",
    "chatter_axis_rad_s": "chattering: thrust-axis travel [rad/s]",
    "thrust_peak_db": "thrust spectral peak [dB] (white: none)",
    "tilt_peak_db": "tilt spectral peak [dB] (white: none)",
}
"""Metrics drawn as maps, with their colour-bar labels."""


def _key(row: dict, plane: Plane) -> tuple:
    return row[plane.x], row[plane.y]


def plane_grid(rows: Sequence[dict], plane: Plane, controller: str, metric: str,
               spec: StudySpec) -> tuple[np.ndarray, np.ndarray]:
    """Median of ``metric`` over the seeds per cell of ``plane`` (y, x), and the cells where a
    seed diverged (NaN where the cell has no flight)."""
    base = spec.base
    others = [a for a in AXES if a not in (plane.x, plane.y)]
    sel = [r for r in rows if r["controller"] == controller
           and all(r[a] == getattr(base, a) for a in others)]
    vals = np.full((len(plane.y_values), len(plane.x_values)), math.nan)
    div = np.zeros(vals.shape, dtype=bool)
    for iy, yv in enumerate(plane.y_values):
        for ix, xv in enumerate(plane.x_values):
            cell = [r for r in sel if _key(r, plane) == (xv, yv)]
            if not cell:
                continue
            v = np.array([float(r[metric]) for r in cell])
            vals[iy, ix] = float(np.median(v)) if np.isfinite(v).any() and np.isfinite(v).sum() * 2 > v.size else math.nan
            div[iy, ix] = any(r["diverged"] for r in cell)
    return vals, div


def _fmt(v: float) -> str:
    if not math.isfinite(v):
        return "-"
    a = abs(v)
    return f"{v:.0f}" if a >= 100 else f"{v:.1f}" if a >= 10 else f"{v:.2f}" if a >= 0.1 else f"{v:.3f}"


def write_maps(rows: Sequence[dict], spec: StudySpec, out: Path,
               metrics: Sequence[str] = tuple(MAP_METRICS)) -> list[Path]:
    """One PNG per plane and metric (``maps/<metric>__<x>__<y>.png``).

    Returns
    -------
    list of Path
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out) / "maps"
    out.mkdir(parents=True, exist_ok=True)
    ctrls = list(spec.controllers)
    ncol = min(3, len(ctrls))
    nrow = math.ceil(len(ctrls) / ncol)
    paths = []
    for plane in spec.planes:
        for metric in metrics:
            grids = {c: plane_grid(rows, plane, c, metric, spec) for c in ctrls}
            allv = np.concatenate([g[0][np.isfinite(g[0])] for g in grids.values()] + [np.zeros(0)])
            lo, hi = (float(np.min(allv)), float(np.max(allv))) if allv.size else (0.0, 1.0)
            log = metric in ("rmse_tail_m", "chatter_axis_rad_s") and lo > 0 and hi / lo > 20
            fig, axes = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 3.0 * nrow + 0.6), squeeze=False)
            norm = matplotlib.colors.LogNorm(lo, hi) if log else matplotlib.colors.Normalize(lo, hi)
            im = None
            for k, c in enumerate(ctrls):
                ax = axes[k // ncol][k % ncol]
                vals, div = grids[c]
                im = ax.imshow(np.ma.masked_invalid(vals), origin="lower", cmap="viridis", norm=norm,
                               aspect="auto")
                for iy in range(vals.shape[0]):
                    for ix in range(vals.shape[1]):
                        txt = "x" if div[iy, ix] else _fmt(vals[iy, ix])
                        ax.text(ix, iy, txt, ha="center", va="center", fontsize=7,
                                color="red" if div[iy, ix] else "white")
                ax.set_xticks(range(len(plane.x_values)), [str(v) for v in plane.x_values], fontsize=7)
                ax.set_yticks(range(len(plane.y_values)), [str(v) for v in plane.y_values], fontsize=7)
                ax.set_title(c, fontsize=9)
                if k // ncol == nrow - 1:
                    ax.set_xlabel(AXES[plane.x].label, fontsize=8)
                if k % ncol == 0:
                    ax.set_ylabel(AXES[plane.y].label, fontsize=8)
            for k in range(len(ctrls), nrow * ncol):
                axes[k // ncol][k % ncol].axis("off")
            fig.suptitle(f"{MAP_METRICS.get(metric, metric)}: median of {len(spec.seeds)} seeds "
                         f"(x: a seed diverged)", fontsize=10)
            if im is not None:
                fig.colorbar(im, ax=axes, shrink=0.8)
            p = out / f"{metric}__{plane.x}__{plane.y}.png"
            fig.savefig(p, dpi=90)
            plt.close(fig)
            paths.append(p)
    return paths
