"""Figures of a flight log: tracking, errors, observer estimates, commands, phases (PNG, headless)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from offboard_fxt.errors import UserError
from offboard_fxt.outputs import output_dir
from offboard_fxt.runtime.flightlog import read_log

_PHASE_COLORS = {
    "streaming": "#dddddd", "offboard": "#cccccc", "arming": "#bbbbbb", "takeoff": "#cfe8ff",
    "tracking": "#e6ffe6", "landing": "#fff2cc", "autoland": "#ffe0b3", "hold": "#ffcccc",
}


_DRAWN = ("t_s", "phase", "x_m", "y_m", "z_m", "xd_m", "yd_m", "zd_m", "ex_m", "ey_m", "ez_m",
          "dhat_x_m_s2", "dhat_y_m_s2", "dhat_z_m_s2", "thrust_cmd_n", "thrust_sent_n", "thrust_norm",
          "roll_rad", "roll_cmd_rad", "pitch_rad", "pitch_cmd_rad", "state_age_ms", "compute_ms", "rtt_ms")
"""The log columns the figures draw (a log of an earlier version without the others is drawn too)."""


def _phase_bands(ax, t, phase) -> None:
    if t.size == 0:
        return
    start = 0
    for i in range(1, t.size + 1):
        if i == t.size or phase[i] != phase[start]:
            c = _PHASE_COLORS.get(str(phase[start]))
            if c:
                ax.axvspan(t[start], t[min(i, t.size - 1)], color=c, alpha=0.6, lw=0)
            start = i


def plot_log(log_path, out_dir) -> list[Path]:
    """Draw the flight figures of a log.

    Parameters
    ----------
    log_path : str or Path
        ``flight.csv``, ``flight.mcap`` or the directory holding them.
    out_dir : str or Path
        Directory for the PNG files (created).

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    UserError
        If the log cannot be read.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    try:
        config, c = read_log(log_path)
    except (OSError, ValueError, KeyError) as exc:
        raise UserError(f"cannot read flight log {log_path}: {exc}") from exc
    missing = [k for k in _DRAWN if k not in c]
    if missing:
        raise UserError(f"{log_path} is not an offboard-fxt flight log (missing columns: "
                        f"{', '.join(missing[:5])}{' ...' if len(missing) > 5 else ''})")
    t = c["t_s"]
    if t.size == 0:
        raise UserError(f"flight log {log_path} has no rows")
    out = output_dir(out_dir)
    t = t - t[0]
    phase = c["phase"]
    fly = np.isfinite(c["xd_m"])
    files: list[Path] = []
    title = config.get("mission", "flight")

    def save(fig, name):
        fig.tight_layout()
        files.append(out / f"{name}.png")
        fig.savefig(files[-1], dpi=110)
        plt.close(fig)

    # tracking: 3-D path and per-axis
    fig = plt.figure(figsize=(12, 5))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax3.plot(c["x_m"], c["y_m"], c["z_m"], label="vehicle")
    ax3.plot(c["xd_m"][fly], c["yd_m"][fly], c["zd_m"][fly], "--", label="reference")
    ax3.set_xlabel("east [m]")
    ax3.set_ylabel("north [m]")
    ax3.set_zlabel("up [m]")
    ax3.legend()
    for k, (a, ad) in enumerate((("x_m", "xd_m"), ("y_m", "yd_m"), ("z_m", "zd_m"))):
        ax = fig.add_subplot(3, 2, 2 * (k + 1))
        _phase_bands(ax, t, phase)
        ax.plot(t, c[a], label=a[0])
        ax.plot(t[fly], c[ad][fly], "--", label=ad[:2])
        ax.set_ylabel(f"{'ENU'[k]} [m]")
        ax.legend(loc="upper left", fontsize=7)
    ax.set_xlabel("vehicle time [s]")
    fig.suptitle(f"{title}: tracking")
    save(fig, "tracking")

    def series(name, cols, ylabel, extra=None):
        fig, ax = plt.subplots(figsize=(10, 4))
        _phase_bands(ax, t, phase)
        for col in cols:
            ax.plot(t, c[col], label=col)
        if extra:
            extra(ax)
        ax.set_xlabel("vehicle time [s]")
        ax.set_ylabel(ylabel)
        ax.legend(loc="upper left", fontsize=8, ncol=3)
        ax.grid(alpha=0.3)
        ax.set_title(f"{title}: {name}")
        save(fig, name)

    series("errors", ["ex_m", "ey_m", "ez_m"], "position error [m]",
           lambda ax: ax.plot(t, np.sqrt(c["ex_m"] ** 2 + c["ey_m"] ** 2 + c["ez_m"] ** 2), "k", lw=0.8,
                              label="|e|"))
    series("observer", ["dhat_x_m_s2", "dhat_y_m_s2", "dhat_z_m_s2"], "disturbance estimate [m/s^2]")
    series("commands", ["thrust_cmd_n", "thrust_sent_n"], "thrust [N]",
           lambda ax: ax.twinx().plot(t, c["thrust_norm"], "r:", lw=0.8))
    series("attitude", ["roll_rad", "roll_cmd_rad", "pitch_rad", "pitch_cmd_rad"], "angle [rad]")
    series("link", ["state_age_ms", "compute_ms", "rtt_ms"], "[ms]")

    # phases as a timeline
    names = [p for p in dict.fromkeys(phase.tolist()) if p]
    fig, ax = plt.subplots(figsize=(10, 2.5))
    idx = np.array([names.index(p) if p in names else -1 for p in phase])
    ax.step(t, idx, where="post")
    ax.set_yticks(range(len(names)), names)
    ax.set_xlabel("vehicle time [s]")
    ax.set_title(f"{title}: phases")
    save(fig, "phases")
    return files
