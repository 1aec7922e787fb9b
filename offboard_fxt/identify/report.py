"""Output of an identification: the mission ``vehicle:`` section, the flight gains with their
Theorem-6 bound, a rich table and figures of measured against fitted responses."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import yaml

from offboard_fxt.control.bounds import fxt_local_gain, theorem6_bound
from offboard_fxt.control.config import FxtGains, ObserverParams
from offboard_fxt.identify.analyze import Identification

SHIPPED_GAINS = {"c1": 1.0, "c2": 1.0, "b": 0.5, "delta": 0.3, "k1": 1.0, "k2": 1.0, "br": 0.5,
                 "k3": 0.3, "eps": 0.2}
"""The shipped helix missions' FxT gains (tuned on x500)."""
SHIPPED_OBSERVER = {"tp_s": 2.0, "p": 0.5, "eps_o": 0.005, "gamma": 200.0, "mu": 0.001, "k0": 0.0}
REFERENCE_RESPONSE_S = 0.21
"""Effective response time (attitude tau + attitude dead time + thrust lag) of x500 on the
bundled plant, as identified; the shipped gains are known to fly it."""


def flight_gains(thrust_lag_s: float, attitude_tau_s: float, delay_s: float = 0.0) -> dict:
    """Flight gains for the identified vehicle.

    Provisional rule, kept in this one function so the project's vehicle-derived rule replaces
    it in one line: the shipped gains, with their rates (c2, k2, and c1, k1 so the nonsingular
    and reaching shapes keep their ratio) scaled by ``min(1, T_ref / T)``, ``T`` the vehicle's
    effective response time ``attitude_tau + delay + thrust_lag`` and ``T_ref`` x500's.

    Parameters
    ----------
    thrust_lag_s, attitude_tau_s, delay_s : float
        Identified thrust lag, attitude time constant and loop dead time [s].

    Returns
    -------
    dict
        FxT gains (control-law.md section 13 names).
    """
    t_eff = sum(v for v in (thrust_lag_s, attitude_tau_s, delay_s) if math.isfinite(v))
    s = min(1.0, REFERENCE_RESPONSE_S / t_eff) if t_eff > 0 else 1.0
    g = dict(SHIPPED_GAINS)
    for k in ("c1", "c2", "k1", "k2"):
        g[k] = round(g[k] * s, 4)
    return g


def gains_summary(gains: dict) -> dict:
    """Theorem-6 bound (ideal form) and the local gain near e = 0 of a gain set."""
    fg = FxtGains(**gains)
    obs = ObserverParams(**SHIPPED_OBSERVER)
    return {"theorem6_bound_s": theorem6_bound(fg, obs), "local_gain_1_s": fxt_local_gain(fg)}


def vehicle_section(ident: Identification, *, mass_kg: float, g_m_s2: float = 9.81,
                    max_tilt_deg: float = 35.0) -> dict:
    """The mission ``vehicle:`` section (fields of ``mission/schema.py`` VEHICLE) from the fits.

    ``thrust_max_n`` = ``m (K (1 - h) + g)``: the thrust at full command of the fitted affine model.
    """
    from offboard_fxt.mission import schema

    known = {f.name for f in schema.VEHICLE}
    v: dict = {"mass_kg": float(mass_kg), "g_m_s2": float(g_m_s2)}
    vert = ident.vertical
    if vert is not None:
        v["hover_thrust"] = round(vert["hover_thrust"].value, 4)
        tmax = mass_kg * (vert["gain_m_s2"].value * (1.0 - vert["hover_thrust"].value) + g_m_s2)
        if tmax > mass_kg * g_m_s2:
            v["thrust_max_n"] = round(tmax, 3)
    v["max_tilt_deg"] = max_tilt_deg
    extra = {"thrust_lag_s": vert["lag_s"].value if vert else math.nan,
             "attitude_tau_s": ident.attitude_tau_s,
             "attitude_dead_time_s": ident.attitude_dead_time_s,
             "thrust_dead_time_s": vert["dead_time_s"].value if vert else math.nan,
             "link_delay_s": ident.link_delay.value}
    for k, val in extra.items():
        if k in known and math.isfinite(val):  # fields the schema knows go into the section
            v[k] = round(val, 4)
    return {k: val for k, val in v.items() if k in known}


def identified_values(ident: Identification) -> dict:
    """Plain numbers of the identification (value and std of each), for JSON and the bench."""
    out: dict = {"problems": list(ident.problems), "source": ident.source, "speed": ident.speed}
    for name, f in (("vertical", ident.vertical), ("roll", ident.roll), ("pitch", ident.pitch)):
        if f is None:
            out[name] = None
            continue
        out[name] = {k: {"value": e.value, "std": e.std, "unit": e.unit} for k, e in f.params.items()}
        out[name].update(model=f.model, rms=f.rms, r2=f.r2, n=f.n, excitation=f.excitation)
    out["link_delay_s"] = dataclasses.asdict(ident.link_delay)
    out["echo_delay_s"] = dataclasses.asdict(ident.echo_delay)
    return out


def write_vehicle_yaml(path: Path, ident: Identification, vehicle: dict, gains: dict, bound: dict) -> Path:
    """Write the ``vehicle:``, ``controller:`` and ``observer:`` sections as mission YAML."""
    v = ident.vertical
    lines = [
        "# Identified by offboard-fxt identify from " + ident.source,
        "# Paste these sections into a mission file (offboard_fxt/examples/missions/ for examples).",
    ]
    if v is not None:
        lines.append(f"# thrust lag {v['lag_s']}, thrust dead time {v['dead_time_s']}, "
                     f"thrust gain {v['gain_m_s2']}")
    for axis in ("roll", "pitch"):
        f = getattr(ident, axis)
        if f is not None:
            lines.append(f"# {axis}: tau {f['tau_s']}, dead time {f['dead_time_s']}, "
                         f"bandwidth {f['bandwidth_hz']}")
    lines.append(f"# link delay (one way, TIMESYNC) {ident.link_delay}; setpoint transport "
                 f"{ident.echo_delay}")
    lines.append(f"# gains: Theorem-6 bound (ideal) {bound['theorem6_bound_s']:.2f} s, local gain "
                 f"{bound['local_gain_1_s']:.2f} 1/s")
    doc = {"vehicle": vehicle, "controller": {"name": "fxt", "gains": gains}, "observer": SHIPPED_OBSERVER}
    path.write_text("\n".join(lines) + "\n" + yaml.safe_dump(doc, sort_keys=False))
    return path


def print_report(ident: Identification, vehicle: dict, gains: dict, bound: dict, console=None) -> None:
    """The identification table (rich)."""
    from rich.console import Console
    from rich.table import Table

    con = console or Console()
    tab = Table(title=f"offboard-fxt identify: {ident.source}")
    tab.add_column("quantity")
    tab.add_column("estimate +- 1 sigma", justify="right")
    tab.add_column("model / note")
    v = ident.vertical
    if v is not None:
        tab.add_row("hover thrust", str(v["hover_thrust"]), "level hover, normalized")
        tab.add_row("thrust gain", str(v["gain_m_s2"]), "vertical accel per unit thrust")
        tab.add_row("thrust lag", str(v["lag_s"]), "first order")
        tab.add_row("thrust dead time", str(v["dead_time_s"]), "from the state's time stamp")
        tab.add_row("vertical drag", str(v["drag_1_s"]), f"fit r2 {v.r2:.2f}, {v.n} samples")
    for axis in ("roll", "pitch"):
        f = getattr(ident, axis)
        if f is not None:
            tab.add_row(f"{axis} time constant", str(f["tau_s"]), f"first order + dead time, r2 {f.r2:.3f}")
            tab.add_row(f"{axis} dead time", str(f["dead_time_s"]), f"gain {f['gain'].value:.3f}")
            tab.add_row(f"{axis} bandwidth", str(f["bandwidth_hz"]), "1 / (2 pi tau)")
    tab.add_row("link delay (one way)", str(ident.link_delay), "TIMESYNC RTT / 2")
    tab.add_row("setpoint transport", str(ident.echo_delay), "ATTITUDE_TARGET echo")
    tab.add_row("gains", ", ".join(f"{k} {val:g}" for k, val in gains.items()), "vehicle-derived rule")
    tab.add_row("Theorem-6 bound", f"{bound['theorem6_bound_s']:.2f} s", "ideal form (control/bounds.py)")
    con.print(tab)
    for p in ident.problems:
        con.print(f"[yellow]note:[/yellow] {p}")


def plot_fits(ident: Identification, out_dir: Path) -> list[Path]:
    """PNG figures of measured vs fitted responses; returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    files = []
    panels = [("vertical", ident.vertical, "vertical velocity [m/s]", 1.0),
              ("roll", ident.roll, "roll [deg]", 180 / math.pi),
              ("pitch", ident.pitch, "pitch [deg]", 180 / math.pi)]
    for name, f, label, scale in panels:
        if f is None:
            continue
        fig, ax = plt.subplots(figsize=(9, 3.5))
        ax.plot(f.t_s, f.measured * scale, ".", ms=2, label="measured")
        ax.plot(f.t_s, f.fitted * scale, "-", lw=1, label="fitted model")
        ax.set_xlabel("vehicle time [s]")
        ax.set_ylabel(label)
        ax.set_title(f"{name}: " + ", ".join(f"{k} {e}" for k, e in f.params.items()
                                             if k in ("lag_s", "tau_s", "dead_time_s", "hover_thrust")),
                     fontsize=9)
        ax.legend(loc="upper right", fontsize=8)
        fig.tight_layout()
        p = out_dir / f"identify_{name}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        files.append(p)
    return files
