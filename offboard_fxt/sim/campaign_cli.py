"""``offboard-fxt campaign``: Monte Carlo robustness campaigns (see :mod:`offboard_fxt.sim.campaign`)."""

from __future__ import annotations

import argparse
import shlex
import sys
import time

from offboard_fxt.cliargs import SEED_MAX, Number, seed
from offboard_fxt.errors import UserError
from offboard_fxt.sim.campaign.spec import CAMPAIGN_FIELDS, RUNS_MAX

DEFAULT_CONTROLLERS = "fxt,ft,smc,pid,geometric"

WORKERS_MAX = 64
"""Largest number of local worker processes (each holds a run of up to 135 MB)."""


def _opt(name: str, integer: bool = False) -> Number:
    """The argparse type of a campaign setting: its :data:`CAMPAIGN_FIELDS` bounds."""
    return Number.of(CAMPAIGN_FIELDS[name], integer=integer)


def register(subparsers) -> None:
    """Add the ``campaign`` command."""
    p = subparsers.add_parser(
        "campaign",
        help="Monte Carlo campaign: many seeds and initial errors, every controller on the same seeds",
        description=(
            "Fly every controller over N seeded disturbance realisations and random initial "
            "errors on the paper's scenario; resumable (finished runs in --out are kept); writes "
            "runs.csv, summary.json/.md, box plots and the settling-time CDF."
        ),
    )
    p.add_argument("--controllers", default=DEFAULT_CONTROLLERS,
                   help=f"comma-separated controllers (default {DEFAULT_CONTROLLERS}; "
                        "also fxt-singular, smc-tanh, ft-tanh, geometric-obs)")
    p.add_argument("--case", default="2", choices=["none", "1", "2"], help="disturbance case (default 2)")
    p.add_argument("--runs", type=Number(1, RUNS_MAX, integer=True), default=20,
                   help="runs per controller (default 20)")
    p.add_argument("--ic-spread", type=_opt("ic_spread", integer=True), default=0, metavar="M",
                   help="M initial-error magnitudes log-spaced over 0.01..100 m (random "
                        "directions); reports settling time against initial error")
    p.add_argument("--ic-error", type=_opt("ic_error_m"), default=0.5, metavar="M",
                   help="half-width of the uniform random initial error per axis [m] (default 0.5)")
    p.add_argument("--latency-ms", type=_opt("latency_ms"), default=0.0, metavar="L",
                   help="age of the state the controller sees [ms] (default 0)")
    p.add_argument("--duration", type=_opt("duration_s"), default=20.0, metavar="S",
                   help="seconds per run (default 20)")
    p.add_argument("--seed", type=seed, default=1,
                   help="seed of run 0; run i uses seed+i (default 1)")
    p.add_argument("--control-rate", type=_opt("control_rate_hz"), default=250.0, metavar="HZ",
                   help="position-loop rate [Hz] (default 250)")
    p.add_argument("--thrust-max", type=_opt("thrust_max_n"), default=None, metavar="N",
                   help="thrust ceiling of the shared guards [N] (default: unlimited, as the paper)")
    p.add_argument("--workers", type=Number(1, WORKERS_MAX, integer=True), default=None,
                   metavar="W", help=f"local worker processes, 1..{WORKERS_MAX} (default: all "
                                     "cores; 1 = in this process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on a Dask distributed scheduler (e.g. tcp://host:8786)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--out", required=True, metavar="DIR", help="campaign directory")
    p.set_defaults(func=main)


def progress_bar(console, label: str):
    """The progress bar of a run of many tasks (``campaign``, ``study``): count, the last
    result (task field ``last``), elapsed and remaining time."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return Progress(TextColumn(f"[bold]{label}"), BarColumn(), MofNCompleteColumn(),
                    TextColumn("{task.fields[last]}"), TimeElapsedColumn(), TimeRemainingColumn(),
                    console=console, transient=False)


def main(args: argparse.Namespace) -> int:
    """Run the campaign with a progress bar, then print the summary table."""
    from rich.console import Console
    from rich.markup import escape

    from offboard_fxt.sim.campaign import (
        CampaignSpec,
        RunStore,
        check_controllers,
        collect,
        execute,
        make_tasks,
    )

    if args.seed + args.runs - 1 > SEED_MAX:
        raise UserError(f"--seed {args.seed} with --runs {args.runs}: the last run's seed would "
                        f"pass {SEED_MAX}")
    controllers = check_controllers(args.controllers.split(","))
    spec = CampaignSpec(
        case=args.case,
        duration_s=args.duration,
        seed=args.seed,
        ic_error_m=args.ic_error,
        ic_spread=args.ic_spread,
        latency_ms=args.latency_ms,
        control_rate_hz=args.control_rate,
        thrust_max_n=args.thrust_max,
    )
    from pathlib import Path

    from offboard_fxt.outputs import check_output_dir

    store = RunStore(check_output_dir(args.out))
    store.check_spec(spec)
    tasks = make_tasks(controllers, args.runs, spec)
    done0 = sum(store.done(t) for t in tasks)
    console = Console(stderr=True)
    where = f"Dask scheduler {args.scheduler}" if args.scheduler else (
        f"{args.workers} worker(s)" if args.workers else "all cores")
    console.print(
        f"campaign: {len(tasks)} runs ({len(controllers)} controllers x {args.runs} seeds"
        + (f" x {args.ic_spread} magnitudes" if args.ic_spread else "")
        + f"), {done0} already done in {escape(args.out)}, on {escape(where)}"
    )
    t0 = time.perf_counter()
    with progress_bar(console, "campaign") as progress:
        bar = progress.add_task("runs", total=len(tasks), completed=done0, last="")

        def on_done(task, row):
            ts = row.get("settle_time_pos_s")
            last = f"{task.controller} #{task.index}: ts={'never' if ts is None else f'{ts:.2f}s'}"
            progress.update(bar, advance=1, last=last)

        n_new = execute(tasks, store, workers=args.workers, scheduler=args.scheduler, on_done=on_done)
    wall = time.perf_counter() - t0
    command = "offboard-fxt " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv else None
    result = collect(tasks, store, controllers, spec, figures=not args.no_figures, command=command)
    out = Console()
    if not out.is_terminal:
        out = Console(width=140)
    _print_table(result, out)
    console.print(
        f"{n_new} runs simulated in {wall:.1f} s"
        + (f" ({n_new / wall:.2f} runs/s)" if n_new and wall > 0 else "")
        + f"; outputs in {escape(args.out)}: "
        + ", ".join(escape(Path(p).name) for p in result.files.values())
    )
    return 0


SHORT_NAMES = {
    "settle_time_pos_s": "ts_pos [s]",
    "rmse_pos_m": "RMSE_pos [m]",
    "peak_pos_m": "peak_pos [m]",
    "rmse_att_rad": "RMSE_att [rad]",
    "chatter_index": "C [N m/s]",
    "max_abs_torque": "max|tau| [N m]",
    "energy_torque": "E_tau",
}


def _print_table(result, console) -> None:
    from rich.table import Table

    from offboard_fxt.sim.campaign import _fmt

    n = max((v["settle_time_pos_s"]["n"] for v in result.summary.values()), default=0)
    table = Table(title=f"case {result.spec.case}, {n} runs per controller (never = not settled, - = no value)")
    table.add_column("controller")
    table.add_column("stat")
    for m in SHORT_NAMES.values():
        table.add_column(m, justify="right")
    table.add_column("diverged", justify="right")
    for c in result.controllers:
        s = result.summary[c]
        for k in ("median", "p90", "worst"):
            cells = [_fmt(s[m][k], "never" if m.startswith("settle") else "-") for m in SHORT_NAMES]
            first = k == "median"
            table.add_row(c if first else "", k, *cells,
                          f"{s['diverged']['count']}/{s['diverged']['n']}" if first else "",
                          end_section=(k == "worst"))
    console.print(table)
    if result.fixed_time_bound_s is not None:
        console.print(f"FxT position fixed-time bound (Theorem 6, ideal): {result.fixed_time_bound_s:.3g} s")
    if result.ic_table:
        t2 = Table(title="position settling time [s] vs initial error: median (worst)")
        t2.add_column("controller")
        first_rows = next(iter(result.ic_table.values()))
        for r in first_rows:
            t2.add_column(f"{r['e0_m']:g} m", justify="right")
        for c, rows in result.ic_table.items():
            t2.add_row(c, *[f"{_fmt(r['median_s'], 'never')} ({_fmt(r['worst_s'], 'never')})" for r in rows])
        console.print(t2)
