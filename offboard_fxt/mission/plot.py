"""Figures of a mission's reference: 3-D path and position/velocity/acceleration/yaw time series."""

from __future__ import annotations

import os

import numpy as np


def plot_mission(mission, out_dir: str, *, dt_s: float = 0.02) -> list[str]:
    """Write ``path3d.png`` and ``timeseries.png`` of ``mission`` into ``out_dir``.

    Parameters
    ----------
    mission : Mission
        A loaded mission.
    out_dir : str
        Existing directory.
    dt_s : float
        Sampling step [s].

    Returns
    -------
    list of str
        Paths written.
    """
    import matplotlib

    matplotlib.use("Agg")  # files only: never needs a display
    import matplotlib.pyplot as plt

    traj = mission.trajectory()
    ts = np.arange(0.0, traj.duration_s + dt_s / 2, dt_s)
    s = traj.sample_many(ts)
    phases = traj.pieces
    written = []

    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    seg_of = np.array([traj.segment_at(t)[0] for t in ts])
    for i in np.unique(seg_of):
        sel = seg_of == i
        kind = mission.segments[i].kind
        ax.plot(*s["pos"][sel].T, lw=1.5, label=f"{i}: {kind}")
    ax.scatter(*s["pos"][0], color="k", marker="o", label="arming position")
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")
    ax.set_zlabel("z up [m]")
    ax.set_title(f"{mission.name}: reference path (local ENU)")
    ax.legend(fontsize=7, loc="upper left")
    p = os.path.join(out_dir, "path3d.png")
    fig.savefig(p, dpi=120, bbox_inches="tight")
    plt.close(fig)
    written.append(p)

    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
    for row, (key, label) in enumerate(
        (("pos", "position [m]"), ("vel", "velocity [m/s]"), ("acc", "acceleration [m/s^2]"))
    ):
        for k, name in enumerate("xyz"):
            axes[row].plot(ts, s[key][:, k], label=name)
        axes[row].set_ylabel(label)
        axes[row].legend(loc="upper right", fontsize=8)
    axes[3].plot(ts, np.degrees(s["yaw"]), label="yaw [deg]")
    axes[3].set_ylabel("yaw [deg]")
    axes[3].set_xlabel("t [s]")
    for a in axes:
        for t0, _, _, _ in phases[1:]:
            a.axvline(t0, color="0.8", lw=0.6, zorder=0)
        a.grid(alpha=0.3)
    axes[0].set_title(f"{mission.name}: reference (grey lines: segment joins)")
    p = os.path.join(out_dir, "timeseries.png")
    fig.savefig(p, dpi=120, bbox_inches="tight")
    plt.close(fig)
    written.append(p)
    return written
