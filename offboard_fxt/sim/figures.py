"""PNG figures of a run (like the paper's figures 2-9) and of a comparison (like figures 10-15
and 18-20, with zoomed insets)."""

from __future__ import annotations

import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, never a window
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.axes_grid1.inset_locator import inset_axes, mark_inset  # noqa: E402

AXES_POS = ("x", "y", "z")
AXES_ATT = (r"$\phi$", r"$\theta$", r"$\psi$")
COLORS = {"fxt": "C3", "smc": "C0", "ft": "C2", "smc-tanh": "C9", "ft-tanh": "C8",
          "fxt-singular": "C1", "pid": "C4", "geometric": "C5"}
LABELS = {"fxt": "FxT (57)", "smc": "SMC", "ft": "FT", "smc-tanh": "SMC-tanh",
          "ft-tanh": "FT-tanh", "fxt-singular": "FxT (46)", "pid": "PID", "geometric": "geometric"}


def _save(fig, path: Path) -> Path:
    with warnings.catch_warnings():
        # Inset axes are not laid out by tight_layout; the main axes still are.
        warnings.simplefilter("ignore", UserWarning)
        fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _three(title: str, ylabels, t, series, refs=None, ref_label="reference", est_label=None):
    fig, axs = plt.subplots(3, 1, figsize=(7.5, 6.5), sharex=True)
    for i, ax in enumerate(axs):
        ax.plot(t, series[:, i], lw=1.0, label=est_label or "actual")
        if refs is not None:
            ax.plot(t, refs[:, i], "--", lw=1.0, label=ref_label)
        ax.set_ylabel(ylabels[i])
        ax.grid(alpha=0.3)
    axs[0].set_title(title)
    axs[0].legend(loc="upper right", fontsize=8)
    axs[-1].set_xlabel("time [s]")
    return fig


RUN_FIGURES = ("observer_position.png", "observer_attitude.png", "position_tracking.png",
               "attitude_tracking.png", "velocity_tracking.png", "virtual_controls.png",
               "torques.png", "trajectory_3d.png")
"""The files :func:`run_figures` writes (``sim``)."""

COMPARE_FIGURES = tuple(f"error_{a}.png" for a in AXES_POS) + tuple(
    f"torque_u{j + 2}.png" for j in range(3)) + ("trajectory_3d.png", "observer_error.png")
"""The files :func:`compare_figures` writes (``compare``)."""


def run_figures(result, out_dir, label: str = "") -> list[Path]:
    """Figures of one run (observer, tracking, velocity, virtual controls, torques, 3-D path).

    Parameters
    ----------
    result : SimResult
        The run.
    out_dir : path
        Directory for the PNG files.
    label : str
        Controller label for titles.

    Returns
    -------
    list of Path
        The files written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t = result.t
    lab = label or LABELS.get(result.meta.get("controller", ""), "")
    files = []
    files.append(_save(_three(f"{lab}: position disturbance and observer estimate",
                              [f"$d_{a}$ [m/s$^2$]" for a in AXES_POS], t, result.dhat[:, :3],
                              result.d[:, :3], "true $d$", r"$\hat d$"),
                       out / "observer_position.png"))
    files.append(_save(_three(f"{lab}: attitude disturbance and observer estimate",
                              [f"$d$ {a} [rad/s$^2$]" for a in AXES_ATT], t, result.dhat[:, 3:],
                              result.d[:, 3:], "true $d$", r"$\hat d$"),
                       out / "observer_attitude.png"))
    files.append(_save(_three(f"{lab}: position tracking", [f"{a} [m]" for a in AXES_POS], t,
                              result.pos, result.ref_pos), out / "position_tracking.png"))
    files.append(_save(_three(f"{lab}: attitude tracking", [f"{a} [rad]" for a in AXES_ATT], t,
                              result.euler, result.att_ref, "command-filtered reference"),
                       out / "attitude_tracking.png"))
    files.append(_save(_three(f"{lab}: velocity tracking", [f"v{a} [m/s]" for a in AXES_POS], t,
                              result.vel, result.ref_vel), out / "velocity_tracking.png"))
    files.append(_save(_three(f"{lab}: virtual controls", [f"$U_{a}$ [m/s$^2$]" for a in AXES_POS],
                              t, result.U), out / "virtual_controls.png"))
    files.append(_save(_three(f"{lab}: attitude torques",
                              [f"$u_{j}$ [N m]" for j in (2, 3, 4)], t, result.torques),
                       out / "torques.png"))
    fig = plt.figure(figsize=(6.5, 5.5))
    ax = fig.add_subplot(projection="3d")
    ax.plot(*result.ref_pos.T, "--", lw=1.0, label="reference")
    ax.plot(*result.pos.T, lw=1.0, label=lab or "actual")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(fontsize=8)
    files.append(_save(fig, out / "trajectory_3d.png"))
    return files


def _zoom(ax, t, curves, window, colors):
    lo, hi = window
    if hi > t[-1] or lo < t[0]:
        # A short run: zoom on its last fifth instead.
        lo, hi = t[0] + 0.8 * (t[-1] - t[0]), t[-1]
    m = (t >= lo) & (t <= hi)
    if m.sum() < 2:
        return
    ins = inset_axes(ax, width="38%", height="45%", loc="upper right", borderpad=1.0)
    ymin, ymax = np.inf, -np.inf
    for y, c in zip(curves, colors, strict=True):
        ins.plot(t[m], y[m], color=c, lw=0.8)
        ymin, ymax = min(ymin, np.min(y[m])), max(ymax, np.max(y[m]))
    pad = 0.1 * (ymax - ymin + 1e-12)
    ins.set_xlim(lo, hi)
    ins.set_ylim(ymin - pad, ymax + pad)
    ins.tick_params(labelsize=7)
    ins.grid(alpha=0.3)
    mark_inset(ax, ins, loc1=3, loc2=4, fc="none", ec="0.5", lw=0.6)


def compare_figures(results: dict, out_dir, zoom_s=(8.0, 10.0),
                    torque_zoom_s=(9.0, 9.5)) -> list[Path]:
    """Comparison figures: per-axis position errors and per-channel torques, each with a zoomed
    inset on ``zoom_s``, plus the 3-D paths and the observer error.

    Parameters
    ----------
    results : dict of str to SimResult
        Runs keyed by controller name (same scenario).
    out_dir : path
        Directory for the PNG files.
    zoom_s : (float, float)
        Time window of the position-error insets [s].
    torque_zoom_s : (float, float)
        Time window of the torque insets [s] (short, so chattering is visible).

    Returns
    -------
    list of Path
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = list(results)
    colors = [COLORS.get(n, None) for n in names]
    files = []
    for i, a in enumerate(AXES_POS):
        fig, ax = plt.subplots(figsize=(7.5, 4.2))
        curves = []
        for n, c in zip(names, colors, strict=True):
            r = results[n]
            ax.plot(r.t, r.err_pos[:, i], color=c, lw=1.0, label=LABELS.get(n, n))
            curves.append(r.err_pos[:, i])
        ax.set_xlabel("time [s]")
        ax.set_ylabel(f"$e_{a}$ [m]")
        ax.set_title(f"position error {a}")
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)
        t = results[names[0]].t
        _zoom(ax, t, [c[: len(t)] for c in curves], zoom_s, colors)
        files.append(_save(fig, out / f"error_{a}.png"))
    # The singular law (46) spikes to ~1e3 N m; scale on the others so they stay readable.
    scale_names = [n for n in names if n != "fxt-singular"] or names
    for j in range(3):
        fig, ax = plt.subplots(figsize=(7.5, 4.2))
        for n, c in reversed(list(zip(names, colors, strict=True))):
            r = results[n]
            ax.plot(r.t, r.torques[:, j], color=c, lw=0.8, label=LABELS.get(n, n),
                    alpha=0.5 if n == "fxt-singular" else 1.0)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(f"$u_{j + 2}$ [N m]")
        ax.set_title(f"attitude torque $u_{j + 2}$")
        ax.grid(alpha=0.3)
        h, lab = ax.get_legend_handles_labels()
        ax.legend(h[::-1], lab[::-1], loc="lower right", fontsize=8)
        lim = max(np.max(np.abs(results[n].torques[:, j])) for n in scale_names)
        ax.set_ylim(-1.15 * lim, 1.15 * lim)
        t = results[names[0]].t
        _zoom(ax, t, [results[n].torques[: len(t), j] for n in scale_names], torque_zoom_s,
              [COLORS.get(n) for n in scale_names])
        files.append(_save(fig, out / f"torque_u{j + 2}.png"))
    fig = plt.figure(figsize=(6.5, 5.5))
    ax = fig.add_subplot(projection="3d")
    first = results[names[0]]
    ax.plot(*first.ref_pos.T, "k--", lw=1.0, label="reference")
    for n, c in zip(names, colors, strict=True):
        ax.plot(*results[n].pos.T, color=c, lw=0.9, label=LABELS.get(n, n))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(fontsize=8)
    files.append(_save(fig, out / "trajectory_3d.png"))
    fig, axs = plt.subplots(2, 1, figsize=(7.5, 5.5), sharex=True)
    for n, c in zip(names, colors, strict=True):
        r = results[n]
        err = r.d - r.dhat
        axs[0].plot(r.t, np.linalg.norm(err[:, :3], axis=1), color=c, lw=0.8, label=LABELS.get(n, n))
        axs[1].plot(r.t, np.linalg.norm(err[:, 3:], axis=1), color=c, lw=0.8)
    axs[0].set_ylabel(r"$\|d - \hat d\|$ pos [m/s$^2$]")
    axs[1].set_ylabel(r"$\|d - \hat d\|$ att [rad/s$^2$]")
    for ax in axs:
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axs[0].legend(fontsize=8)
    axs[1].set_xlabel("time [s]")
    files.append(_save(fig, out / "observer_error.png"))
    return files
