"""``offboard-fxt mission check|plot|convert``: validate, draw and import mission files."""

from __future__ import annotations

import os
import sys

from offboard_fxt.cliargs import Number
from offboard_fxt.errors import ConfigError, UserError
from offboard_fxt.mission.fields import PLAN_SPEED
from offboard_fxt.outputs import check_output_dir, check_output_file, output_dir


def _warn(line: str) -> None:
    print(f"offboard-fxt: warning: {line}", file=sys.stderr)


def _load(path: str, speed_m_s: float | None = None, airframe: str | None = None):
    from offboard_fxt.mission import loader, qgc

    text = loader._read_text(path)
    if qgc.sniff(path, text):
        return loader.mission_from_text(path, text, speed_m_s=speed_m_s, warn=_warn,
                                        vehicle=airframe)
    if speed_m_s is not None:
        raise UserError("--speed applies only to QGroundControl .plan / WPL files")
    if airframe is not None:
        raise UserError("--airframe applies only to QGroundControl .plan / WPL files "
                        "(a YAML mission names its vehicle in its vehicle section)")
    return loader.parse_mission_text(text, path)


def _print_summary(summary) -> None:
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    m = summary.mission
    bad = {v.where for v in summary.violations}
    # the name and the path are the user's text, never markup ("survey [v2]")
    table = Table(title=Text(f"mission {m.name} ({m.source_path})"), title_justify="left")
    for col in (
        "#",
        "segment",
        "start s",
        "duration s",
        "length m",
        "max speed m/s",
        "max acc m/s^2",
        "max tilt deg",
        "max thrust N",
        "limits",
    ):
        table.add_column(col, justify="right" if col not in ("segment", "limits") else "left")
    for s in summary.segments:
        table.add_row(
            str(s.index),
            s.kind,
            f"{s.t_start_s:.2f}",
            f"{s.duration_s:.2f}",
            f"{s.length_m:.2f}",
            f"{s.max_speed_m_s:.2f}",
            f"{s.max_acc_m_s2:.2f}",
            f"{s.max_tilt_deg:.1f}",
            f"{s.max_thrust_n:.1f}",
            "[red]EXCEEDED[/red]" if s.where in bad else "ok",
        )
    table.add_row(
        "",
        "total",
        "",
        f"{summary.duration_s:.2f}",
        f"{summary.length_m:.2f}",
        f"{summary.max_speed_m_s:.2f}",
        f"{summary.max_acc_m_s2:.2f}",
        f"{summary.max_tilt_deg:.1f}",
        f"{summary.max_thrust_n:.1f}",
        "ok" if summary.ok else f"[red]{len(summary.violations)} exceeded[/red]",
        style="bold",
    )
    console = Console(width=140)
    console.print(table)
    v, s = m.vehicle, m.safety
    console.print(
        f"limits: speed {s.max_speed_m_s:g} m/s, tilt {m.max_tilt_deg:g} deg, thrust "
        f"{v.thrust_max_n:.3g} N (mass {v.mass_kg:g} kg, hover {v.hover_thrust:g}), geofence "
        f"{s.geofence.describe() if s.geofence else 'none'}; controller {m.controller.name}"
    )
    console.print(
        f"lowest point: z = {summary.lowest_z_m:.2f} m at t = {summary.lowest_t_s:.2f} s "
        f"(relative to the arming position; below 0 is refused)"
    )
    for sg, st in zip(m.segments, summary.segments, strict=False):
        if sg.kind == "waypoints":
            bound = f"bound {sg.max_deviation_m:g} m" if sg.path == "smooth" else "stop at each point"
            console.print(
                f"segment {st.index} (waypoints, path {sg.path}): largest deviation from the "
                f"straight lines between its points {st.max_deviation_m:.2f} m ({bound})"
            )


def dialect_fields(mission, autopilot: str) -> list[str]:
    """The mission fields that matter on ``autopilot`` (``px4`` or ``ardupilot``), one line each,
    with the autopilot parameter each must agree with."""
    from offboard_fxt.control.config import THR_MIN_NORM

    v = mission.vehicle
    hover = (f"vehicle.hover_thrust = {v.hover_thrust:g}: the only vehicle value the thrust "
             "conversion uses (u = F / (m g) * hover_thrust, and the controller's F is m times an "
             "acceleration, so the mass cancels); after a flight, put back the summary's "
             "'implied hover thrust' (or --hover-thrust)")
    tilt = f"tilt limit {mission.max_tilt_deg:g} deg (vehicle/safety max_tilt_deg)"
    if autopilot == "ardupilot":
        return [
            hover + "; ArduPilot's MOT_THST_HOVER is a learned estimate (it read 0.39 on a quad "
            "that hovered at 0.36-0.37): prefer the implied value",
            tilt + ": keep it within ANGLE_MAX",
            "GUID_OPTIONS bit 3 (thrust is thrust, not climb rate): checked, or set, by fly",
            f"lowest thrust sent {THR_MIN_NORM:g}",
        ]
    return [
        hover + "; PX4's MPC_THR_HOVER is where to read it first",
        tilt + ": keep it within MPC_TILTMAX_AIR",
        f"lowest thrust sent {THR_MIN_NORM:g} (MPC_THR_MIN)",
        "COM_OF_LOSS_T: how long PX4 flies the last setpoint when the stream stops (then its failsafe)",
    ]


def _check(args) -> int:
    from offboard_fxt.mission.check import raise_on_violation, summarize

    mission = _load(args.file, args.speed, args.airframe)
    summary = summarize(mission)
    _print_summary(summary)
    print(f"fields that matter on {args.autopilot}:")
    for line in dialect_fields(mission, args.autopilot):
        print(f"  - {line}")
    for v in summary.violations[1:]:
        print(
            f"offboard-fxt: error: {mission.source_path}: {v.where}: {v.message}", file=sys.stderr
        )
    _print_gain_report(mission)
    raise_on_violation(summary)
    return 0


def _print_gain_report(mission) -> None:
    """Theorem-6 bound of the gains in use and the rules they must meet on this vehicle."""
    from offboard_fxt.control.tuning import gain_report

    v = mission.vehicle
    d = mission.controller.derived
    if d is not None:
        import dataclasses

        print(d.describe())
        if d.gains_auto:
            g = dataclasses.asdict(mission.controller.gains)
            print("  gains: " + ", ".join(f"{k} {x:.4g}" for k, x in g.items()))
        if d.observer_auto:
            o = dataclasses.asdict(mission.observer)
            print("  observer: " + ", ".join(f"{k} {x:.4g}" if isinstance(x, float) else f"{k} {x}"
                                             for k, x in o.items()))
    lines, warns = gain_report(mission.controller.name, mission.controller.gains, mission.observer,
                               thrust_lag_s=v.thrust_lag_s, attitude_tau_s=v.attitude_tau_s,
                               velocity_noise_m_s=v.velocity_noise_m_s)
    for line in lines:
        print(line)
    for w in warns:
        _warn(f"{mission.source_path}: {w}")


def _plot(args) -> int:
    from offboard_fxt.mission.plot import plot_mission

    check_output_dir(args.out)
    mission = _load(args.file, args.speed, args.airframe)
    output_dir(args.out)
    for path in plot_mission(mission, args.out):
        print(path)
    return 0


def _convert(args) -> int:
    from offboard_fxt.mission import loader, qgc
    from offboard_fxt.mission.check import summarize

    if os.path.exists(args.output) and os.path.exists(args.file) \
            and os.path.samefile(args.output, args.file):
        raise UserError(f"-o {args.output}: is the plan being converted; write the mission to "
                        "another file (the plan would be lost)")
    check_output_file(args.output, "-o")
    text = loader._read_text(args.file)
    if not qgc.sniff(args.file, text):
        raise ConfigError(
            args.file,
            "",
            "expected a QGroundControl .plan (JSON) or 'QGC WPL 110' file, found neither",
        )
    conv = qgc.convert(args.file, text, speed_m_s=args.speed,
                       sections=qgc.vehicle_defaults(args.airframe or qgc.DEFAULT_AIRFRAME))
    for w in conv.warnings:
        _warn(w)
    out_text = qgc.to_yaml(conv)
    # the file written is read back as any mission is, so its messages name its own lines
    mission = loader.parse_mission_text(
        out_text, args.output, base_dir=os.path.dirname(os.path.abspath(args.output))
    )
    summary = summarize(mission)
    underground = [v for v in summary.violations if v.field == "ground"]
    if underground:  # a path into the ground is not a limit to tune later: write nothing
        v = underground[0]
        i = list(mission.segment_where).index(v.where) if v.where in mission.segment_where else -1
        where = conv.segment_where[i] if 0 <= i < len(conv.segment_where) else v.where
        raise ConfigError(args.file, where, v.message)
    try:
        with open(args.output, "w", encoding="utf-8") as fh:
            fh.write(out_text)
    except OSError as exc:
        raise UserError(f"cannot write {args.output} ({exc.strerror})") from None
    print(
        f"wrote {args.output}: {len(mission.segments)} segments, {summary.duration_s:.1f} s, "
        f"{summary.length_m:.1f} m"
    )
    for v in summary.violations:
        _warn(f"{args.output}: {v.where}: {v.message}")
    return 0


def register(subparsers) -> None:
    """Add ``mission check|plot|convert`` to the top-level parser."""
    p = subparsers.add_parser(
        "mission", help="check, plot and convert mission files", description=__doc__.splitlines()[0]
    )
    sub = p.add_subparsers(dest="mission_command", metavar="ACTION", parser_class=type(p))
    sub.required = True
    speed_help = "horizontal speed [m/s] for .plan/WPL imports (default: the plan's hoverSpeed)"
    airframe_help = ("vehicle of a .plan/WPL import: bundled airframe name or airframe YAML; it "
                     "takes that vehicle's mass, hover thrust and flight gains (default: x500)")

    c = sub.add_parser("check", help="validate a mission and print what it needs")
    c.add_argument("file", help="mission YAML, QGC .plan or QGC WPL 110 file")
    c.add_argument("--speed", type=Number.of(PLAN_SPEED), default=None, metavar="M_S", help=speed_help)
    c.add_argument("--airframe", default=None, metavar="NAME|FILE", help=airframe_help)
    c.add_argument("--autopilot", choices=("px4", "ardupilot"), default="px4",
                   help="name the mission fields that matter on this autopilot, and its parameters")
    c.set_defaults(func=_check)

    pl = sub.add_parser("plot", help="draw the 3-D path and the reference time series (PNG)")
    pl.add_argument("file", help="mission YAML, QGC .plan or QGC WPL 110 file")
    pl.add_argument("--out", required=True, metavar="DIR", help="output directory")
    pl.add_argument("--speed", type=Number.of(PLAN_SPEED), default=None, metavar="M_S", help=speed_help)
    pl.add_argument("--airframe", default=None, metavar="NAME|FILE", help=airframe_help)
    pl.set_defaults(func=_plot)

    cv = sub.add_parser("convert", help="convert a QGC .plan / WPL file into a mission YAML")
    cv.add_argument("file", help="QGC .plan or QGC WPL 110 file")
    cv.add_argument("-o", "--output", required=True, metavar="FILE", help="mission YAML to write")
    cv.add_argument("--speed", type=Number.of(PLAN_SPEED), default=None, metavar="M_S", help=speed_help)
    cv.add_argument("--airframe", default=None, metavar="NAME|FILE", help=airframe_help)
    cv.set_defaults(func=_convert)
