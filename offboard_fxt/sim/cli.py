"""``offboard-fxt sim`` and ``offboard-fxt compare``: the paper's study from the command line."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from rich.markup import escape

from offboard_fxt.cliargs import Number, seed
from offboard_fxt.control.config import SLIDING_MODE_NAMES
from offboard_fxt.errors import UserError
from offboard_fxt.sim.campaign import controller_labels, resolve_label
from offboard_fxt.sim.scenario import SIM_CONTROL_RATE, SIM_DURATION

TABLE_COLUMNS = (
    ("settle_time_pos_s", "ts_pos [s]", "{:.3g}"),
    ("settle_time_att_s", "ts_att [s]", "{:.3g}"),
    ("rmse_pos_m", "RMSE_pos [m]", "{:.3g}"),
    ("peak_pos_m", "peak_pos [m]", "{:.3g}"),
    ("rmse_att_rad", "RMSE_att [rad]", "{:.3g}"),
    ("chatter_index", "C [N m/s]", "{:.3g}"),
    ("max_abs_torque", "max|tau| [N m]", "{:.3g}"),
    ("energy_torque", "E_tau", "{:.3g}"),
    ("observer_max_err_after_tp", "obs max", "{:.3g}"),
    ("observer_rms_err_after_tp", "obs RMS", "{:.3g}"),
    ("fixed_time_bound_s", "bound [s]", "{:.3g}"),
)


def _fmt(v, f):
    if v is None:
        return "-"
    return f.format(v)


def metrics_table(rows: dict, title: str):
    """A rich table of section-14 metrics, one row per run."""
    from rich.table import Table

    table = Table(title=title)
    table.add_column("controller")
    for _, head, _ in TABLE_COLUMNS:
        table.add_column(head, justify="right")
    for name, m in rows.items():
        table.add_row(name, *[_fmt(m.get(k), f) for k, _, f in TABLE_COLUMNS])
    return table


def _short_run_note(duration_s: float) -> str | None:
    """Why RMSE, peak and chattering are blank in a run too short to have them."""
    from offboard_fxt.sim.metrics import AFTER_TRANSIENT_S

    if duration_s > AFTER_TRANSIENT_S:
        return None
    return (f"RMSE_pos, peak_pos, RMSE_att and C count t >= {AFTER_TRANSIENT_S:g} s only "
            f"(control-law.md section 14): blank in a {duration_s:g} s run")


def _runner(progress, label: str):
    task = progress.add_task(label, total=1.0)

    def cb(frac: float) -> None:
        progress.update(task, completed=frac)

    return cb


def _make_progress(console):
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                    TimeElapsedColumn(), console=console, transient=False)


def _table_console():
    from rich.console import Console

    c = Console()
    if not c.is_terminal:
        # Piped output: do not fold the table into 80 columns.
        c = Console(width=200)
    return c


def _json_dump(obj, path: Path) -> None:
    path.write_text(json.dumps(obj, indent=2, allow_nan=False) + "\n")


def _out_dir(path: str, own: tuple[str, ...]) -> Path:
    """The ``--out`` folder, cleared of an earlier sim / compare run's outputs (``own``, the two
    commands' figures and a ``discrete`` folder of them): a run with fewer outputs
    (``--no-figures``) must not leave the earlier run's beside its own. A folder holding
    anything else (another kind of run, a picture of one's own) is refused, not touched."""
    from offboard_fxt.outputs import output_dir
    from offboard_fxt.sim.figures import COMPARE_FIGURES, RUN_FIGURES

    mine = set(own) | set(RUN_FIGURES) | set(COMPARE_FIGURES)
    out = output_dir(path)
    sub = out / "discrete"
    entries = list(out.iterdir()) + (list(sub.iterdir()) if sub.is_dir() else [])
    # a file named discrete, or a folder inside discrete, is foreign like anything unnamed
    foreign = sorted(str(p.relative_to(out)) for p in entries
                     if not ((p.is_file() and p.name in mine) or (p == sub and p.is_dir())))
    if foreign:
        raise UserError(f"--out {path}: holds files of another kind of run ({', '.join(foreign[:3])}"
                        f"{', ...' if len(foreign) > 3 else ''}): give an empty folder or one an earlier "
                        "sim or compare wrote")
    for p in entries:
        if p.is_file():
            p.unlink()
    if sub.is_dir():
        sub.rmdir()  # emptied above; a discrete run writes it again
    return out


def cmd_sim(args) -> int:
    """Run one controller on the paper scenario; write log.csv, metrics.json and figures."""
    from rich.console import Console

    from offboard_fxt.sim.figures import run_figures
    from offboard_fxt.sim.paper import run_paper

    if args.control_rate is None and args.controller not in SLIDING_MODE_NAMES:
        raise UserError(f"--controller {args.controller}: needs --control-rate HZ (the "
                        "continuous mode exists for the sliding-mode laws only)")
    out = _out_dir(args.out, ("log.csv", "metrics.json", "run.json"))
    console = Console(stderr=True)
    mode = "continuous" if args.control_rate is None else f"discrete {args.control_rate:g} Hz"
    with _make_progress(console) as prog:
        try:
            name, gains = resolve_label(args.controller)
            res = run_paper(name, args.case, seed=args.seed, duration_s=args.duration,
                            control_rate_hz=args.control_rate, gains=gains,
                            progress=_runner(prog, f"{args.controller} case {args.case} {mode}"))
        except ValueError as exc:
            raise UserError(str(exc)) from None
    if res.meta.get("diverged"):
        console.print(f"[red]warning: the run diverged at t = {res.t[-1]:.3f} s[/red]")
    m = res.metrics()
    res.to_csv(out / "log.csv")
    record = dict(m)
    record.update(controller=args.controller, case=str(args.case), seed=args.seed, mode=res.meta["mode"],
                  control_rate_hz=res.meta["control_rate_hz"], duration_s=args.duration,
                  diverged=res.meta["diverged"])
    _json_dump(record, out / "metrics.json")
    _json_dump({k: v for k, v in res.meta.items()}, out / "run.json")
    if not args.no_figures:
        run_figures(res, out)
    _table_console().print(metrics_table({args.controller: m}, f"case {args.case}, {mode}"))
    note = _short_run_note(args.duration)
    if note:
        console.print(note)
    console.print(f"wrote {escape(str(out))}/log.csv, metrics.json, run.json"
                  + ("" if args.no_figures else " and figures"))
    return 0


def cmd_compare(args) -> int:
    """Run FxT, FT and SMC (plus the ablations) on one scenario; one table, metrics.json, figures."""
    from rich.console import Console

    from offboard_fxt.sim.figures import compare_figures
    from offboard_fxt.sim.paper import ABLATIONS, PAPER_CONTROLLERS, run_paper

    if args.timing == "continuous" and args.control_rate is not None:
        raise UserError(f"--control-rate {args.control_rate:g}: not used with --timing continuous "
                        "(give --timing discrete or both, or leave the rate out)")
    timing = args.timing or ("discrete" if args.control_rate is not None else "continuous")
    rate = args.control_rate if args.control_rate is not None else 250.0
    names = list(PAPER_CONTROLLERS) + (list(ABLATIONS) if args.ablations else [])
    out = _out_dir(args.out, ("metrics.json", "metrics_discrete.json", "run.json"))
    console = Console(stderr=True)
    modes = {"continuous": [None], "discrete": [rate], "both": [None, rate]}[timing]
    all_results: dict = {}
    with _make_progress(console) as prog:
        for r in modes:
            label = "continuous" if r is None else f"{r:g} Hz"
            for n in names:
                all_results[(r, n)] = run_paper(n, args.case, seed=args.seed,
                                                duration_s=args.duration, control_rate_hz=r,
                                                progress=_runner(prog, f"{n:13s} {label}"))
    stdout = _table_console()
    for r in modes:
        label = "continuous" if r is None else f"discrete {r:g} Hz"
        results = {n: all_results[(r, n)] for n in names}
        metrics = {n: res.metrics() for n, res in results.items()}
        fname = "metrics.json" if r is modes[0] else "metrics_discrete.json"
        _json_dump(metrics, out / fname)
        stdout.print(metrics_table(metrics, f"case {args.case}, {label}"))
        if not args.no_figures:
            sub = out if r is modes[0] else out / "discrete"
            compare_figures(results, sub)
        for n, res in results.items():
            if res.meta.get("diverged"):
                console.print(f"[red]warning: {n} diverged at t = {res.t[-1]:.3f} s[/red]")
    if timing == "both":
        from rich.table import Table

        tab = Table(title=f"discrete {rate:g} Hz minus continuous (relative change)")
        tab.add_column("controller")
        keys = ("settle_time_pos_s", "rmse_pos_m", "chatter_index", "max_abs_torque", "energy_torque",
                "observer_max_err_after_tp")
        for k in keys:
            tab.add_column(k, justify="right")
        for n in names:
            mc, md = all_results[(None, n)].metrics(), all_results[(rate, n)].metrics()
            cells = []
            for k in keys:
                a, b = mc.get(k), md.get(k)
                cells.append("-" if a in (None, 0) or b is None else f"{(b - a) / abs(a):+.1%}")
            tab.add_row(n, *cells)
        stdout.print(tab)
    _json_dump({"case": str(args.case), "seed": args.seed, "duration_s": args.duration,
                "timing": timing, "control_rate_hz": rate if timing != "continuous" else None,
                "controllers": names,
                "configuration": {n: all_results[(modes[0], n)].meta["configuration"]
                                  for n in names}}, out / "run.json")
    note = _short_run_note(args.duration)
    if note:
        console.print(note)
    console.print(f"wrote {escape(str(out))}/metrics.json" + ("" if args.no_figures else " and figures"))
    return 0


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seed", type=seed, default=1,
                   help="seed of the case-2 random part, 0..2**32-1 (default 1)")
    p.add_argument("--duration", type=Number.of(SIM_DURATION), default=SIM_DURATION.default,
                   help="simulated time [s] (default 20)")
    p.add_argument("--control-rate", type=Number.of(SIM_CONTROL_RATE), default=None, metavar="HZ",
                   help="run the position loop at HZ (1-1000) with zero-order hold (default: "
                        "continuous, controllers evaluated inside the integrator)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")


def register(subparsers) -> None:
    """Add ``sim`` and ``compare`` to the top-level parser."""
    p = subparsers.add_parser("sim", help="simulate one controller on the paper scenario",
                              description=cmd_sim.__doc__)
    p.add_argument("--controller", choices=controller_labels(), default="fxt",
                   help="position controller (the same names as campaign --controllers)")
    p.add_argument("--case", choices=("none", "1", "2"), default="1", help="disturbance case")
    _common(p)
    p.set_defaults(func=cmd_sim)
    p = subparsers.add_parser("compare", help="FxT vs FT vs SMC on the paper scenario",
                              description=cmd_compare.__doc__)
    p.add_argument("--case", choices=("1", "2"), default="1", help="disturbance case")
    p.add_argument("--ablations", action="store_true",
                   help="also run SMC-tanh, FT-tanh and the singular FxT (46)")
    p.add_argument("--timing", choices=("continuous", "discrete", "both"), default=None,
                   help="timing mode (default: continuous, or discrete when --control-rate is given); "
                        "'both' also prints the change of every metric")
    _common(p)
    p.set_defaults(func=cmd_compare)
