"""Output of an identification: the mission ``vehicle:`` section, the flight gains with their
Theorem-6 bound, a rich table and figures of measured against fitted responses."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import yaml

from offboard_fxt.identify.analyze import Identification
from offboard_fxt.runtime.rundir import write_atomic


def flight_gains(ident: Identification, g_m_s2: float = 9.81):
    """Flight gains for the identified vehicle: the project's vehicle-derived rule
    (:func:`offboard_fxt.control.tuning.flight_gains`) fed with the identified thrust lag, the
    attitude loop's own rise time, the velocity noise, and no residual delay (the mission's loop
    predicts over the measured state age and setpoint delay).

    Returns
    -------
    offboard_fxt.control.tuning.FlightGains
    """
    from offboard_fxt.control.tuning import flight_gains as rule

    lag = ident.vertical["lag_s"].value if ident.vertical is not None else 0.0
    att = ident.attitude_rise_s
    noise = ident.velocity_noise.value
    pos = ident.position_noise.value
    return rule(lag, att if math.isfinite(att) else None, delay_s=0.0,
                velocity_noise_m_s=noise if math.isfinite(noise) else 0.0,
                position_noise_m=pos if math.isfinite(pos) else 0.0, g_m_s2=g_m_s2)


def vehicle_section(ident: Identification, *, mass_kg: float, g_m_s2: float = 9.81,
                    max_tilt_deg: float = 35.0) -> dict:
    """The mission ``vehicle:`` section (fields of ``mission/fields.py`` VEHICLE) from the fits.

    ``thrust_max_n`` = ``m (K (1 - h) + g)``: the thrust at full command of the fitted affine model.
    """
    from offboard_fxt.mission import fields

    known = {f.name for f in fields.VEHICLE}
    v: dict = {"mass_kg": float(mass_kg), "g_m_s2": float(g_m_s2)}
    vert = ident.vertical
    if vert is not None:
        v["hover_thrust"] = round(vert["hover_thrust"].value, 4)
        tmax = mass_kg * (vert["gain_m_s2"].value * (1.0 - vert["hover_thrust"].value) + g_m_s2)
        if tmax > mass_kg * g_m_s2:
            v["thrust_max_n"] = round(tmax, 3)
    v["max_tilt_deg"] = max_tilt_deg
    extra = {"thrust_lag_s": vert["lag_s"].value if vert else math.nan,
             "attitude_tau_s": ident.attitude_rise_s,
             "velocity_noise_m_s": ident.velocity_noise.value,
             "position_noise_m": ident.position_noise.value}
    for k, val in extra.items():
        if k in known and math.isfinite(val):  # fields the schema knows go into the section
            v[k] = float(f"{val:.3g}")
    return {k: val for k, val in v.items() if k in known}


def identified_values(ident: Identification) -> dict:
    """Plain numbers of the identification (value and std of each), for JSON and the bench."""
    out: dict = {"problems": list(ident.problems), "source": ident.source, "speed": ident.speed}
    out["thrust_timing"], out["attitude_timing"] = ident.thrust_timing, ident.attitude_timing
    for name, f in (("vertical", ident.vertical), ("thrust_accel", ident.thrust_accel), ("roll", ident.roll),
                    ("pitch", ident.pitch)):
        if f is None:
            out[name] = None
            continue
        out[name] = {k: {"value": e.value, "std": e.std, "unit": e.unit} for k, e in f.params.items()}
        out[name].update(model=f.model, rms=f.rms, r2=f.r2, n=f.n, excitation=f.excitation)
    out["link_delay_s"] = dataclasses.asdict(ident.link_delay)
    out["velocity_noise_m_s"] = dataclasses.asdict(ident.velocity_noise)
    out["position_noise_m"] = dataclasses.asdict(ident.position_noise)
    out["attitude_rise_s"] = ident.attitude_rise_s
    out["echo_delay_s"] = dataclasses.asdict(ident.echo_delay)
    return out


def write_vehicle_yaml(path: Path, ident: Identification, vehicle: dict, fg) -> Path:
    """Write the ``vehicle:``, ``controller:``, ``observer:`` and ``loop:`` sections as mission YAML
    (``fg``: :class:`~offboard_fxt.control.tuning.FlightGains`), whole (a temporary file renamed
    over ``path``). An identification without every fit says so in the file's first line."""
    v = ident.vertical
    missing = [name for name, f in (("thrust (vertical response)", ident.vertical),
                                    ("roll", ident.roll), ("pitch", ident.pitch)) if f is None]
    lines = [f"# INCOMPLETE identification: no fit of {', '.join(missing)}; what is missing is the "
             "starting airframe's value or a default. Check before flying."] if missing else []
    lines += [
        "# Identified by offboard-fxt identify from " + ident.source,
        "# Paste these sections into a mission file (offboard_fxt/examples/missions/ for examples).",
    ]
    if v is not None:
        lines.append(f"# thrust lag {v['lag_s']}, thrust dead time {v['dead_time_s']} (their sum "
                     f"{v['lag_plus_dead_time_s']}), thrust gain {v['gain_m_s2']}")
    for axis in ("roll", "pitch"):
        f = getattr(ident, axis)
        if f is not None:
            lines.append(f"# {axis}: tau {f['tau_s']}, dead time {f['dead_time_s']}, "
                         f"bandwidth {f['bandwidth_hz']}")
    lines.append(f"# link delay (one way, TIMESYNC) {ident.link_delay}; setpoint transport (echo) "
                 f"{ident.echo_delay}; velocity noise {ident.velocity_noise}, position noise "
                 f"{ident.position_noise}")
    lines.append(f"# gains: offboard_fxt.control.tuning.flight_gains: double pole {fg.omega_rad_s:.2f} 1/s "
                 f"(alpha {fg.alpha:.3f}, hold tilt activity {fg.activity_deg:.1f} deg predicted) "
                 f"for tau_eff {fg.tau_eff_s * 1e3:.0f} ms; Theorem-6 bound (ideal) {fg.theorem6_bound_s:.2f} s")
    loop = {"thrust_lag": True, "predict": True, "takeoff_gate": True, "velocity": fg.velocity.velocity,
            "feedforward_lead": True, "tilt_decouple": True}
    if math.isfinite(ident.link_delay.value):
        loop["setpoint_delay_s"] = round(ident.link_delay.value, 4)
    doc = {"vehicle": vehicle,
           "controller": {"name": "fxt", "gains": {k: round(x, 4) for k, x in dataclasses.asdict(fg.gains).items()}},
           "observer": _plain(dataclasses.asdict(fg.observer)), "loop": loop}
    return write_atomic(path, "\n".join(lines) + "\n" + yaml.safe_dump(doc, sort_keys=False))


def _plain(d: dict) -> dict:
    return {k: (round(x, 4) if isinstance(x, float) else x) for k, x in d.items() if x is not None}


def print_report(ident: Identification, fg, console=None) -> None:
    """The identification table (rich)."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table
    from rich.text import Text

    con = console or Console()
    tab = Table(title=Text(f"offboard-fxt identify: {ident.source}"))
    tab.add_column("quantity")
    tab.add_column("estimate +- 1 sigma", justify="right")
    tab.add_column("model / note")
    v = ident.vertical
    if v is not None:
        tab.add_row("hover thrust", str(v["hover_thrust"]), "level hover, normalized")
        tab.add_row("thrust gain", str(v["gain_m_s2"]), "vertical accel per unit thrust")
        a = ident.thrust_accel
        src = (f"first order: velocity {v['lag_from_velocity_s']} and accelerometer "
               f"{v['lag_from_accelerometer_s']} (the latter used where it resolves the lag)") if (
            a is not None and "lag_from_accelerometer_s" in v.params) else "first order, velocity"
        tab.add_row("thrust lag", str(v["lag_s"]), src)
        tab.add_row("thrust dead time", str(v["dead_time_s"]),
                    "from the command's onset (echo): the estimate's delay" if ident.thrust_timing == "onset"
                    else "from the state's time stamp")
        tab.add_row("vertical drag", str(v["drag_1_s"]), f"fit r2 {v.r2:.2f}, {v.n} samples")
    for axis in ("roll", "pitch"):
        f = getattr(ident, axis)
        if f is not None:
            tab.add_row(f"{axis} time constant", str(f["tau_s"]), f"first order + dead time, r2 {f.r2:.3f}")
            tab.add_row(f"{axis} dead time", str(f["dead_time_s"]), f"gain {f['gain'].value:.3f}")
            tab.add_row(f"{axis} bandwidth", str(f["bandwidth_hz"]), "1 / (2 pi tau)")
    tab.add_row("link delay (one way)", str(ident.link_delay), "TIMESYNC RTT / 2")
    tab.add_row("setpoint transport", str(ident.echo_delay), "ATTITUDE_TARGET echo")
    tab.add_row("velocity noise", str(ident.velocity_noise), "residual after a 1 s local fit, largest axis")
    tab.add_row("position noise", str(ident.position_noise), "the same")
    tab.add_row("attitude rise (own)", f"{ident.attitude_rise_s:.4g} s",
                "tau + dead time (commands at their onset)" if ident.attitude_timing == "onset"
                else "tau + dead time - RTT")
    g = dataclasses.asdict(fg.gains)
    tab.add_row("flight gains", ", ".join(f"{k} {val:.3g}" for k, val in g.items()),
                f"control.tuning rule, pole {fg.omega_rad_s:.2f} 1/s")
    tab.add_row("Theorem-6 bound", f"{fg.theorem6_bound_s:.2f} s", "ideal form (control/bounds.py)")
    con.print(tab)
    for p in ident.problems:
        con.print(f"[yellow]note:[/yellow] {escape(p)}")


def plot_fits(ident: Identification, out_dir: Path) -> list[Path]:
    """PNG figures of measured vs fitted responses; returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    files = []
    panels = [("vertical", ident.vertical, "vertical velocity [m/s]", 1.0),
              ("thrust_accel", ident.thrust_accel, "body-up specific force [m/s^2]", 1.0),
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
