"""``offboard-fxt study``: every controller over a grid of vehicles, the maps and the claims."""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

from offboard_fxt.cliargs import Number
from offboard_fxt.errors import UserError
from offboard_fxt.sim.campaign_cli import WORKERS_MAX

SEEDS_MAX = 100
"""Most seeds per vehicle."""

DURATION_MAX_S = 300.0
"""Longest flight [s] (the batch keeps every tick of every flight of a chunk in memory)."""

CHUNK_MAX = 512
"""Most flights per task (one batch)."""

PRESETS = {
    "paper-claims": dict(
        planes=("lag_s=0.01,0.03,0.05,0.1:att=0.5,0.75,1,2",
                "noise_m_s=0,0.021,0.05,0.1:delay_s=0,0.014,0.04,0.08",
                "tw=1.5,2.04,3,4:disturbance=none,case1,case2,wind"),
        seeds=3, duration=30.0),
    "tiny": dict(planes=("lag_s=0.02,0.08:disturbance=none,case1",), seeds=1, duration=6.0),
}
"""Grids by name. ``paper-claims``: three planes of 4 x 4 vehicles around PX4 SIH's nominal
(46 distinct vehicles) x 9 controllers x 3 seeds = 1242 flights of 30 s."""


def register(subparsers) -> None:
    """Add the ``study`` command."""
    from offboard_fxt.study.tuning import STUDY_CONTROLLERS

    p = subparsers.add_parser(
        "study",
        help="every controller over a grid of vehicles: table, robustness maps, the paper's claims",
        description=(
            "Fly every controller on the paper's spiral over a grid of vehicles (motor lag, "
            "attitude bandwidth, velocity noise, state delay, thrust-to-weight, disturbance) and "
            "seeds, each tuned from the vehicle by its family's rule; resumable (finished chunks "
            "in --out are kept). Writes table.csv/.parquet (every flight's metrics), maps/*.png "
            "and claims.md/.json."),
    )
    p.add_argument("--preset", default="paper-claims", choices=sorted(PRESETS), help="grid")
    p.add_argument("--controllers", default=",".join(STUDY_CONTROLLERS),
                   help="comma-separated study controllers")
    p.add_argument("--plane", action="append", default=None, metavar="AXIS=v,..:AXIS=v,..",
                   help="a plane of the grid (repeatable; replaces the preset's); axes: lag_s, att, "
                        "noise_m_s, delay_s, tw, disturbance (none, case1, case2, wind)")
    p.add_argument("--seeds", type=Number(1, SEEDS_MAX, integer=True), default=None,
                   help="seeds per vehicle (default: the preset's)")
    p.add_argument("--duration", type=Number(1.0, DURATION_MAX_S, unit="s"), default=None, metavar="S",
                   help="seconds per flight (default: the preset's)")
    p.add_argument("--rate", type=Number(10.0, 1000.0, unit="Hz"), default=100.0, metavar="HZ",
                   help="control rate [Hz]")
    p.add_argument("--single", action="store_true",
                   help="fly one flight at a time on SimVehicle (the reference path) instead of batched")
    p.add_argument("--chunk", type=Number(1, CHUNK_MAX, integer=True), default=32,
                   help="flights per task (default 32)")
    p.add_argument("--workers", type=Number(1, WORKERS_MAX, integer=True), default=None, metavar="W",
                   help="local worker processes (default: all cores; 1 = in this process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on a Dask distributed scheduler (e.g. tcp://host:8786)")
    p.add_argument("--no-maps", action="store_true", help="skip the PNG maps")
    p.add_argument("--out", required=True, metavar="DIR", help="study directory")
    p.set_defaults(func=main)


def spec_from_args(args: argparse.Namespace):
    """The :class:`~offboard_fxt.study.grid.StudySpec` the options describe."""
    from offboard_fxt.study.grid import StudySpec, parse_plane
    from offboard_fxt.study.tuning import STUDY_CONTROLLERS

    pre = PRESETS[args.preset]
    ctrls = tuple(c.strip() for c in args.controllers.split(",") if c.strip())
    bad = [c for c in ctrls if c not in STUDY_CONTROLLERS]
    if bad or not ctrls:
        raise UserError(f"--controllers: unknown {', '.join(bad) or '(none given)'} "
                        f"(known: {', '.join(STUDY_CONTROLLERS)})")
    seeds = pre["seeds"] if args.seeds is None else args.seeds
    if seeds < 1:
        raise UserError("--seeds: must be at least 1")
    duration = pre["duration"] if args.duration is None else args.duration
    if not duration >= 10.0 / args.rate:
        raise UserError("--duration: must cover at least 10 control ticks")
    if not 10.0 <= args.rate <= 1000.0:
        raise UserError("--rate: must be in [10, 1000] Hz")
    if args.chunk < 1:
        raise UserError("--chunk: must be at least 1")
    planes = tuple(parse_plane(t) for t in (args.plane or pre["planes"]))
    return StudySpec(controllers=ctrls, planes=planes, seeds=tuple(range(1, seeds + 1)),
                     duration_s=float(duration), rate_hz=float(args.rate), chunk=args.chunk)


def main(args: argparse.Namespace) -> int:
    """Run the study with a progress bar, then write the table, the maps and the claims."""
    from rich.console import Console

    from offboard_fxt.sim.campaign_cli import progress_bar
    from offboard_fxt.study.claims import write_claims
    from offboard_fxt.study.maps import write_maps
    from offboard_fxt.study.run import pending, run_study, write_table

    if args.workers is not None and args.workers < 1:
        raise UserError("--workers: must be at least 1")
    try:
        import pyarrow  # noqa: F401  (asked before hours of flights, not after)
    except ImportError:
        raise UserError("the study's Parquet table needs pyarrow: pip install 'offboard-fxt[study]'") from None
    spec = spec_from_args(args)
    out = Path(args.out)
    batched = not args.single
    tasks, done0 = pending(spec, out, batched)
    n_flights = sum(len(t.flights) for t in tasks)
    flights0 = _done_flights(tasks, out)
    console = Console(stderr=True)
    where = f"Dask scheduler {args.scheduler}" if args.scheduler else (
        f"{args.workers} worker(s)" if args.workers else "all cores")
    console.print(f"study: {n_flights} flights ({len(spec.controllers)} controllers x "
                  f"{len(spec.vehicles())} vehicles x {len(spec.seeds)} seeds, {spec.duration_s:g} s "
                  f"at {spec.rate_hz:g} Hz), {len(tasks)} chunks, {done0} already done in {out}, "
                  f"{'batched' if batched else 'single-flight path'}, on {where}")
    t0 = time.perf_counter()
    with progress_bar(console, "study") as progress:
        bar = progress.add_task("flights", total=n_flights, completed=flights0, last="")

        def on_done(task, result):
            rows = result["rows"]
            div = sum(r["diverged"] for r in rows)
            progress.update(bar, advance=len(rows), last=f"{task.controller}: {len(rows)} flights, {div} diverged")

        rows, n_new = run_study(spec, out, batched=batched, workers=args.workers,
                                scheduler=args.scheduler, on_done=on_done)
    wall = time.perf_counter() - t0
    new_flights = n_flights - flights0
    command = "offboard-fxt " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv else None
    files = write_table(rows, out)
    files.update(write_claims(rows, spec, out, command))
    if not args.no_maps:
        maps = write_maps(rows, spec, out)
        files["maps"] = out / "maps"
        console.print(f"{len(maps)} maps in {out / 'maps'}")
    console.print((out / "claims.md").read_text(), markup=False, highlight=False)
    console.print(f"{n_new} chunks simulated in {wall:.1f} s"
                  + (f" ({new_flights / wall:.2f} flights/s)" if n_new and wall > 0 else "")
                  + f"; outputs in {out}: " + ", ".join(Path(p).name for p in files.values()))
    return 0


def _done_flights(tasks, out: Path) -> int:
    """Flights of the chunks already saved in ``out``."""
    from offboard_fxt.sim.campaign import RunStore

    store = RunStore(out)
    return sum(len(t.flights) for t in tasks if store.done(t))
