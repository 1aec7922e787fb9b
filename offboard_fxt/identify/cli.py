"""``offboard-fxt identify``: learn a vehicle in one short flight (or from a log) and write its
mission vehicle section and gains."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

from offboard_fxt.cliargs import Number
from offboard_fxt.errors import UserError
from offboard_fxt.fieldspec import default_of, field_of
from offboard_fxt.identify.excite import MAX_THRUST_AMPLITUDE, MAX_TILT_STEP_DEG
from offboard_fxt.identify.mission import HEIGHT
from offboard_fxt.mission.fields import VEHICLE
from offboard_fxt.runtime.rundir import write_atomic

_GENERATED = "the identification mission"
"""Source name of the generated mission in messages (it is no file the user wrote)."""


def _vehicle_of(args) -> tuple[dict, str]:
    """The vehicle section to fly with and the directory it resolves against."""
    from offboard_fxt.mission.vehicles import named_vehicle

    base = str(Path(__file__).resolve().parents[1] / "examples" / "missions")
    v: dict = {}
    if args.airframe:
        # a bundled name, or a file recognised by its content (relative to where the user is)
        key, value = named_vehicle(args.airframe, ".", "--airframe")
        v[key] = value
    if args.mass_kg is not None:
        v["mass_kg"] = args.mass_kg
    if args.hover_thrust is not None:
        v["hover_thrust"] = args.hover_thrust
    if not v:
        v["airframe"] = "x500"
    return v, base


def _check_vehicle(args, vehicle: dict, base: str, excitation) -> None:
    """Refuse, before anything is created or connected, a vehicle the identification mission
    cannot fly with; the message names the options the user gave, not the generated mission."""
    from offboard_fxt.errors import ConfigError
    from offboard_fxt.identify.flight import build_mission

    try:
        build_mission(vehicle, height_m=args.height, excitation=excitation, base_dir=base,
                      source=_GENERATED)
    except ConfigError as exc:
        if exc.file != _GENERATED:
            raise  # a problem in the named vehicle or airframe file: its own message
        given = [f"{flag} {value}" for flag, value in (("--airframe", args.airframe),
                 ("--mass-kg", args.mass_kg), ("--hover-thrust", args.hover_thrust))
                 if value is not None] or ["the default x500"]
        field = exc.where.path.removeprefix("vehicle.")
        raise UserError(f"{', '.join(given)}: {field}: {exc.message}") from None


def cmd_identify(args) -> int:
    """``offboard-fxt identify URL`` or ``offboard-fxt identify --log flight.csv``."""
    from offboard_fxt.identify.excite import ExcitationConfig
    from offboard_fxt.outputs import check_output_dir, check_output_file

    if (args.url is None) == (args.log is None):
        raise UserError("give a vehicle URL to fly, or --log FLIGHT.csv to analyse (not both)")
    if args.out:
        check_output_file(args.out, "--out")  # before a 44 s flight, not after it
    if args.url is None:
        log = Path(args.log)
        # the fits and figures go next to the log: refuse a place that cannot take them now
        check_output_dir(log if log.is_dir() else log.parent, "--log")
        return _fit_and_write(args, log, None)
    from offboard_fxt.identify.flight import fly_identification
    from offboard_fxt.link.urls import parse_url, resolve_host
    from offboard_fxt.runtime.cli import StatusLine, _make_link, reserve_port
    from offboard_fxt.runtime.rundir import RunDir

    resolve_host(parse_url(args.url))
    try:
        excitation = ExcitationConfig(thrust_amplitude=args.amplitude, tilt_step_deg=args.tilt_step_deg)
    except ValueError as exc:
        raise UserError(f"--amplitude/--tilt-step-deg: {exc}") from None
    sock = reserve_port(args.url)  # a held port is refused at once, naming its holder
    link = None
    try:
        vehicle, base = _vehicle_of(args)
        _check_vehicle(args, vehicle, base, excitation)
        # a new or empty folder only: a reused --dir never overwrites an earlier flight's data
        with RunDir.claim(args.dir, "identify", option="--dir") as run:
            link = _make_link(args.url, args.backend, None, sock)
            status = StatusLine(args.quiet)
            try:
                _, err = fly_identification(link, vehicle, run.path, height_m=args.height,
                                            excitation=excitation, base_dir=base, status=status)
            except ValueError as exc:
                raise UserError(str(exc)) from None
            finally:
                status.end()
            if err is not None and not run.flown():
                raise err  # nothing flown, nothing to fit: the flight's own message
    finally:
        if link is not None:
            link.close()
        elif sock is not None:
            sock.close()
    if err is None:
        return _fit_and_write(args, run.path, None)
    try:
        _fit_and_write(args, run.path, err)
    except Exception as exc:  # noqa: BLE001 - a flight cut short may leave too little to fit
        if isinstance(exc, UserError):
            print(f"offboard-fxt: identify: {exc}", file=sys.stderr)
        else:
            print(f"offboard-fxt: identify: no fit of the flight cut short ({type(exc).__name__}: {exc})",
                  file=sys.stderr)
    raise err


def _fit_and_write(args, log: Path, err: Exception | None) -> int:
    """Fit the log; write ``identified.json``, the figures and (from a complete flight) the
    vehicle section. With the error of a flight cut short (``err``) no vehicle section is
    written."""
    from offboard_fxt.identify.analyze import identify_log
    from offboard_fxt.identify.report import (
        flight_gains,
        identified_values,
        plot_fits,
        print_report,
        vehicle_section,
        write_vehicle_yaml,
    )

    ident = identify_log(log)
    log_dir = Path(ident.source)
    cfg_vehicle = ident.config.get("vehicle", {}) if isinstance(ident.config.get("vehicle"), dict) else {}
    mass = args.mass_kg or cfg_vehicle.get("mass_kg") or default_of(VEHICLE, "mass_kg")
    g = cfg_vehicle.get("g_m_s2") or 9.81
    fg = flight_gains(ident, float(g))
    vehicle = vehicle_section(ident, mass_kg=float(mass), g_m_s2=float(g))
    print_report(ident, fg)
    try:
        figs = plot_fits(ident, log_dir / "figures")
    except OSError as exc:
        print(f"offboard-fxt: identify: figures skipped: {exc.strerror or exc}", file=sys.stderr)
        figs = []
    flight_note = None if err is None else str(err)
    fits = log_dir / "identified.json"
    try:
        write_atomic(fits, json.dumps(
            {**identified_values(ident), "vehicle": vehicle, "gains": dataclasses.asdict(fg.gains),
             "theorem6_bound_s": fg.theorem6_bound_s, "tau_eff_s": fg.tau_eff_s,
             "complete": ident.complete and err is None, "flight_error": flight_note},
            indent=2, default=str) + "\n")
    except OSError as exc:
        raise UserError(f"{fits}: cannot write ({exc.strerror or exc})") from None
    if ident.vertical is not None and err is None:
        dest = Path(args.out) if args.out else log_dir / "vehicle.yaml"
        try:
            dest.parent.mkdir(parents=True, exist_ok=True)
            write_vehicle_yaml(dest, ident, vehicle, fg)
        except OSError as exc:
            raise UserError(f"{dest}: cannot write ({exc.strerror or exc})") from None
        print(f"vehicle section: {dest}")
    elif err is not None:
        # the fits of a flight cut short are shown, not handed on as a vehicle to fly
        print("offboard-fxt: identify: no vehicle section written: the identification flight did not "
              f"complete; 'offboard-fxt identify --log {log_dir}' fits what was flown", file=sys.stderr)
    print(f"log: {log_dir / 'flight.csv'}  fits: {fits}  figures: {len(figs)} in {log_dir / 'figures'}")
    if err is not None:
        return 1
    if not ident.complete:
        missing = [name for name, f in (("thrust (vertical response)", ident.vertical), ("roll", ident.roll),
                                        ("pitch", ident.pitch)) if f is None]
        print(f"offboard-fxt: identify: the log lacks excitation for: {', '.join(missing)} "
              "(see the notes above)", file=sys.stderr)
        return 1
    return 0


def register(subparsers) -> None:
    """Add ``identify`` to the top-level parser."""
    p = subparsers.add_parser(
        "identify", help="identify a vehicle in a short flight (or from a log)",
        description="Fly short hover, thrust-step and tilt-step excitations on a vehicle (or "
        "analyse an existing flight.csv with --log) and write the vehicle section a mission "
        "needs: hover thrust, thrust limit and lag, attitude time constant, the estimate's "
        "noise, with the flight gains and loop options derived from them.")
    p.add_argument("url", nargs="?", default=None, help="vehicle MAVLink URL (omit with --log)")
    p.add_argument("--log", default=None, help="analyse an existing flight.csv instead of flying")
    p.add_argument("--out", default=None, help="vehicle YAML to write (default <log dir>/vehicle.yaml)")
    p.add_argument("--dir", default=None, help="log directory of the flight (default runs/identify-<time>)")
    p.add_argument("--height", type=Number.of(HEIGHT), default=HEIGHT.default,
                   help="hover height [m]")
    p.add_argument("--amplitude", type=Number(0, MAX_THRUST_AMPLITUDE, lo_open=True), default=0.08,
                   help="thrust step size, normalized")
    p.add_argument("--tilt-step-deg", type=Number(0, MAX_TILT_STEP_DEG, lo_open=True, unit="deg"),
                   default=3.0, help="roll/pitch step [deg]")
    p.add_argument("--airframe", default=None, help="airframe to start from (bundled name or YAML; default x500)")
    p.add_argument("--mass-kg", type=Number.of(field_of(VEHICLE, "mass_kg")), default=None,
                   help="vehicle mass [kg] (else the airframe's)")
    p.add_argument("--hover-thrust", type=Number.of(field_of(VEHICLE, "hover_thrust")), default=None,
                   help="starting guess of the hover thrust")
    p.add_argument("--backend", choices=("pymavlink", "mavsdk"), default="pymavlink",
                   help="MAVLink client library for the flight")
    p.add_argument("--quiet", action="store_true", help="no live status line")
    p.set_defaults(func=cmd_identify)
