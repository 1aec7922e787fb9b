"""``offboard-fxt fly``, ``offboard-fxt demo`` and ``offboard-fxt plot``."""

from __future__ import annotations

import contextlib
import math
import sys
import time
from pathlib import Path

from offboard_fxt.cliargs import Number
from offboard_fxt.cliargs import probability as _probability
from offboard_fxt.errors import ConfigError, UserError
from offboard_fxt.runtime.limits import MAX_STREAM_RATE_HZ, MIN_STREAM_RATE_HZ

# ``fly`` claims the vehicle's port right after parsing its options (a second ``fly`` on a live
# flight's URL is refused at once), so parsing them loads no flight code and no numpy: the bounds
# come from modules that load nothing, or are looked up when the option is given.
RATE = Number(MIN_STREAM_RATE_HZ, MAX_STREAM_RATE_HZ, unit="Hz")
"""``--rate``: the runtime's setpoint rate range (10-250 Hz, ``RuntimeConfig.setpoint_rate_hz``'s)."""


def _vehicle_bounds(name: str) -> Number:
    from offboard_fxt.control.vehicle import vehicle_spec

    return Number.of(vehicle_spec(name))


def _plant_bounds(name: str) -> Number:
    import sitl_plant.cli

    return getattr(sitl_plant.cli, name)


HOVER_THRUST = Number.later(lambda: _vehicle_bounds("hover_thrust"))
"""``--hover-thrust``: the vehicle's hover_thrust range (a mission's and a vehicle file's)."""
# the demo's plant options take sitl-plant's own bounds
SPEED = Number.later(lambda: _plant_bounds("SPEED"))
LATENCY_MS = Number.later(lambda: _plant_bounds("LATENCY_MS"))
ESTIMATE_NOISE = Number.later(lambda: _plant_bounds("ESTIMATE_NOISE"))
ESTIMATE_DELAY_MS = Number.later(lambda: _plant_bounds("ESTIMATE_DELAY_MS"))


def _default_mission() -> str:
    """``missions/paper_helix.yaml`` of the working directory, else the copy shipped in the
    package (``offboard_fxt/examples/missions``)."""
    here = Path("missions") / "paper_helix.yaml"
    if here.exists():
        return str(here)
    return str(Path(__file__).resolve().parents[1] / "examples" / "missions" / "paper_helix.yaml")


# --------------------------------------------------------------------------- helpers
class StatusLine:
    """Live one-line status on stderr (rewritten in place on a terminal, every 2 s otherwise)."""

    def __init__(self, quiet: bool = False) -> None:
        self.quiet = quiet
        self.tty = sys.stderr.isatty()
        self._last = -math.inf

    def __call__(self, text: str) -> None:
        if self.quiet:
            return
        if self.tty:
            sys.stderr.write("\r" + text[:150].ljust(150))
            sys.stderr.flush()
        elif time.monotonic() - self._last >= 2.0:
            self._last = time.monotonic()
            print(text, file=sys.stderr, flush=True)

    def end(self) -> None:
        if self.tty and not self.quiet:
            sys.stderr.write("\n")


def _fmt(v, unit="", digits=3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{digits}g}{unit}" if isinstance(v, float) else f"{v}{unit}"


def _with_link(ln: dict) -> str:
    """State age counted from the vehicle's clock: the age since arrival plus the one-way link
    latency, estimated as half the TIMESYNC round trip (the vehicle clock cannot be read directly)."""
    half = ln.get("rtt_ms_p50")
    age = ln["state_age_ms"]
    if half is None or not math.isfinite(half):
        return "- (no TIMESYNC)"
    return " / ".join(_fmt(None if age[k] is None else age[k] + half / 2, " ms") for k in ("p50", "p99"))


def _result_text(summary: dict) -> str:
    """``OK``, ``INTERRUPTED by SIGINT: ...``, ``CRASHED: ...`` or ``FAILED: ...``."""
    if summary.get("result") == "crashed":
        return f"CRASHED: {summary['error'].removeprefix('crashed: ')}"
    if summary.get("result") == "interrupted":
        sig = summary.get("interrupted_by")
        return f"INTERRUPTED ({sig}): {summary['error'].removeprefix(f'interrupted by {sig}: ')}"
    return "OK" if summary["ok"] else f"FAILED: {summary['error']}"


def _ground_text(g: dict) -> str:
    """``2.31 s / 0.0 deg`` (the lift-off decision after arming, the tilt commanded before)."""
    return f"{_fmt(g.get('liftoff_after_arming_s'), ' s')} / {_fmt(g.get('max_tilt_before_liftoff_deg'), ' deg', 2)}"


def _touchdown_text(g: dict) -> str:
    """``47.8 s / 1.2 deg / 3.1 s`` (the touchdown decision after arming, the vehicle's own
    largest tilt from it to the disarm, the time to the disarm)."""
    return " / ".join((_fmt(g.get("touchdown_after_arming_s"), " s"),
                       _fmt(g.get("max_tilt_after_touchdown_deg"), " deg", 2),
                       _fmt(g.get("disarm_after_touchdown_s"), " s")))


def _activity_text(a: dict | None) -> str:
    """``2.10 / 2.20 deg (2 holds, 6 s)`` or ``-`` without a hold."""
    if not a:
        return "-"
    return (f"{a['hold_roll_std_deg']:.2f} / {a['hold_pitch_std_deg']:.2f} deg "
            f"({a['holds']} hold{'s' if a['holds'] != 1 else ''}, {a['hold_s']:.0f} s)")


def _final_phase_text(summary: dict) -> str:
    """The final phase, and for a flight that ended failed the phase it failed from (an
    interrupted or faulted flight ends ``failed`` also when it landed: ``failed (from autoland)``
    says it got that far)."""
    final = summary["final_phase"]
    phases = [p.get("phase") for p in summary.get("phases", [])]
    if final == "failed" and len(phases) >= 2 and phases[-1] == "failed":
        return f"failed (from {phases[-2]})"
    return final


def print_summary(summary: dict, title: str = "flight") -> None:
    """Metrics table of a flight summary (rich)."""
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    tr, ln, hv = summary["tracking"], summary["link"], summary["hover_thrust"]
    # user strings (the mission's name, error messages naming files) are plain text, not markup
    tab = Table(title=Text(f"offboard-fxt {title}: {summary['mission']}"), show_lines=False)
    tab.add_column("metric")
    tab.add_column("value", justify="right")
    rows = [
        ("result", _result_text(summary)),
        ("final phase", _final_phase_text(summary)),
        ("take-off overshoot / RMSE / peak",
         " / ".join(_fmt(summary.get("takeoff", {}).get(k, math.nan), " m")
                    for k in ("overshoot_m", "rmse_m", "peak_m"))),
        ("lift-off after arming / max tilt before it", _ground_text(summary.get("ground") or {})),
        ("touchdown after arming / max tilt / disarm after", _touchdown_text(summary.get("ground") or {})),
        ("tracking RMSE after takeoff", _fmt(tr["rmse_m"], " m")),
        ("peak position error", _fmt(tr["peak_m"], " m")),
        (f"settle time ({tr['settle_band_m']:g} m band)", _fmt(tr["settle_s"], " s")),
        ("tracked duration (vehicle time)", _fmt(tr["duration_s"], " s")),
        ("roll / pitch command std in holds", _activity_text(summary.get("activity"))),
        ("hover thrust configured / implied", f"{_fmt(hv['configured'])} / {_fmt(hv['implied_by_observer'])}"),
        ("state age at use, since arrival p50 / p99",
         f"{_fmt(ln['state_age_ms']['p50'], ' ms')} / {_fmt(ln['state_age_ms']['p99'], ' ms')}"),
        ("state age at use, incl. link (+ RTT/2) p50 / p99", _with_link(ln)),
        ("state -> setpoint compute p50 / p99",
         f"{_fmt(ln['compute_ms']['p50'], ' ms')} / {_fmt(ln['compute_ms']['p99'], ' ms')}"),
        ("setpoint rate (vehicle time)", _fmt(ln["setpoint_rate_hz_vehicle_time"], " Hz")),
        ("link RTT p50 (TIMESYNC)", _fmt(ln["rtt_ms_p50"], " ms")),
        ("plant speed factor", _fmt(ln["speed_factor"])),
        ("saturated ticks", str(ln["saturated_ticks"])),
    ]
    obs = summary.get("observer")
    if obs:
        rows.append(("observer at its bound / z estimate at its clip (ticks)",
                     f"{obs['at_bound_ticks']} / {obs['z_estimate_at_clip_ticks']}"))
    for k, v in rows:
        tab.add_row(Text(k), Text(v))
    Console(stderr=False).print(tab)
    warning = observer_warning(summary)
    if warning:
        Console(stderr=True).print(f"[yellow]warning: {warning}[/yellow]")


OBSERVER_CLIP_WARN_FRACTION = 0.1
"""Share of control ticks with the vertical estimate at its clip above which ``fly``/``demo`` warn."""


def observer_warning(summary: dict) -> str | None:
    """One line when the observer's vertical estimate sat at its clip on more than
    :data:`OBSERVER_CLIP_WARN_FRACTION` of the control ticks: the hover thrust the flight assumed is
    further off than the observer may absorb (else None)."""
    obs = summary.get("observer") or {}
    n, z = obs.get("ticks", 0), obs.get("z_estimate_at_clip_ticks", 0)
    if not n or z <= OBSERVER_CLIP_WARN_FRACTION * n:
        return None
    hv = summary.get("hover_thrust", {})
    return (f"the observer's vertical estimate sat at its clip on {100.0 * z / n:.0f} % of the "
            f"control ticks: the hover thrust {_fmt(hv.get('configured'))} is off by more than the "
            f"observer absorbs (it implies at least {_fmt(hv.get('implied_by_observer'))}); measure "
            "it (offboard-fxt identify) or pass --hover-thrust")


def _load_plan(args):
    from offboard_fxt.mission.loader import load_mission
    from offboard_fxt.runtime.config import RuntimeConfig
    from offboard_fxt.runtime.plan import plan_from_mission

    vehicle = getattr(args, "vehicle", None)
    af = getattr(args, "airframe", None)
    if vehicle is None and af is not None and af != "x500" and not af.startswith("family:"):
        # the demo flies the plant's airframe: the mission's vehicle (and its auto gains) follow
        vehicle = af
    if vehicle is not None:
        from offboard_fxt.mission.vehicles import named_vehicle

        # named by the option the user gave, the file recognised by its content
        named_vehicle(vehicle, ".", "--vehicle" if getattr(args, "vehicle", None) else "--airframe")
    mission = load_mission(str(args.mission), vehicle=vehicle)
    try:
        rc = RuntimeConfig(setpoint_rate_hz=args.rate, rate_feedforward=args.rate_feedforward)
    except ValueError as exc:
        raise UserError(f"--rate: {exc}") from exc
    try:
        return plan_from_mission(mission, rc, hover_thrust=args.hover_thrust)
    except ValueError as exc:
        if args.hover_thrust is not None:  # the value the user gave, not the mission file
            raise UserError(f"--hover-thrust {args.hover_thrust:g}: {exc}") from None
        raise ConfigError(str(args.mission), "", str(exc)) from exc


def _make_link(url: str, backend: str, signing_key: str | None, sock=None):
    """Open the link (a listening URL binds its port now, alone: a port another program holds
    is refused here, naming it, before anything is sent); ``sock``: the port reserved by
    :func:`reserve_port`."""
    if backend == "mavsdk":
        if signing_key:
            raise UserError("--signing-key needs the pymavlink backend (MAVSDK cannot sign)")
        from offboard_fxt.link.mavsdk_link import MavsdkLink

        if sock is not None:
            sock.close()  # MAVSDK binds the port itself (after its own check)
        return MavsdkLink(url)
    from offboard_fxt.link.pymavlink_link import PymavlinkLink
    from offboard_fxt.signing import load_signing_key

    key = load_signing_key(signing_key) if signing_key else None
    return PymavlinkLink(url, signing_key=key, sock=sock)


def reserve_port(url: str):
    """Take a listening URL's port before anything slow starts, so a second program on a live
    flight's port is refused at once, naming the holder.

    Returns
    -------
    socket.socket or None
        The UDP socket bound to a ``udpin`` address alone (hand it to :func:`_make_link`); None
        for other URLs (a ``tcpin`` port another program listens on, and a serial device another
        program has locked, are refused here too; the link takes the device's lock when it opens).

    Raises
    ------
    PortInUse
        The port is held.
    """
    from offboard_fxt.link.urls import parse_url
    from offboard_fxt.ports import (
        PortInUse,
        bind_udp,
        device_holder,
        device_in_use_message,
        in_use_message,
        port_is_bound,
    )

    u = parse_url(url)
    if u.kind == "udpin":
        return bind_udp(u.host, u.port, u.text)
    if u.kind == "tcpin" and port_is_bound("tcp", u.port):
        raise PortInUse(in_use_message("tcp", u.host, u.port, u.text))
    if u.kind == "serial" and device_holder(u.device):
        raise PortInUse(device_in_use_message(u.device))
    return None


def _fly(link, url: str, args, log_dir: Path, plan, view=None) -> tuple[dict | None, Exception | None, str | None]:
    """Fly ``plan`` over an open ``link`` (rows also to the live ``view``, if any); the summary
    (from memory: also when it could not be written), the flight's error, and a line saying where
    the summary went if not to ``log_dir``."""
    from offboard_fxt.errors import FlightError
    from offboard_fxt.runtime.flight import Flight
    from offboard_fxt.runtime.flightlog import summary_text
    from offboard_fxt.runtime.rundir import keep_summary

    if not args.quiet:
        print(f"waiting for an autopilot heartbeat on {url} (up to {plan.runtime.connect_timeout_s:g} s)",
              file=sys.stderr, flush=True)
    status = StatusLine(args.quiet)
    flight = Flight(link, plan, log_dir, status=status, log_listeners=[view] if view else [])
    err = None
    try:
        flight.run()
    except FlightError as exc:
        err = exc  # raised again by the command after the table, with its exit code
    finally:
        status.end()
        if flight.log is not None:
            flight.log.wait_mcap()  # written after the flight, from its CSV
    summary, note = flight.last_summary, None
    if summary is not None and flight.log is not None and flight.log.summary_error is not None:
        note = keep_summary(summary_text(summary), flight.log.summary_path)
    return summary, err, note


def _written(out: Path, figures: list) -> str:
    """What the run wrote, for the last line (only files that exist; empty if none)."""
    parts = [f"{label}: {out / name}" for label, name in (("log", "flight.csv"), ("mcap", "flight.mcap"),
                                                           ("summary", "summary.json"))
             if (out / name).exists()]
    if figures:
        parts.append(f"figures: {len(figures)} in {out / 'figures'}")
    return "  ".join(parts)


def _answered(summary: dict) -> bool:
    """True when the vehicle answered (the flight left CONNECTING): else the metrics table
    would only repeat the error line in a column of dashes."""
    return any(p.get("phase") not in ("connecting", "failed") for p in summary.get("phases", []))


def _report(summary: dict | None, title: str, out: Path, figures: list, note: str | None) -> None:
    """The metrics table (once the vehicle answered), what was written, and where a summary
    went that could not go to ``out``."""
    if summary and _answered(summary):
        print_summary(summary, title)
    written = _written(out, figures)
    if written:
        print(written)
    if note:
        print(f"offboard-fxt: {note}", file=sys.stderr)


# --------------------------------------------------------------------------- commands
def cmd_fly(args) -> int:
    """``offboard-fxt fly URL --mission FILE``."""
    from offboard_fxt.link.urls import parse_url, resolve_host

    resolve_host(parse_url(args.url))  # a bad URL or host is one line before anything starts
    # a held port is refused before anything else loads (the mission, numpy, the link library):
    # a second fly on a live flight's URL exits within the interpreter's start-up
    sock = reserve_port(args.url)
    link = None
    try:
        from offboard_fxt.runtime.rundir import RunDir

        plan = _load_plan(args)  # bad input: refused before a folder is made
        with RunDir.claim(args.log, "fly", option="--log") as run:
            with _live_view(args, plan) as view:
                link = _make_link(args.url, args.backend, getattr(args, "signing_key", None), sock)
                summary, err, note = _fly(link, args.url, args, run.path, plan, view)
            _report(summary, "fly", run.path, [], note)
    finally:
        if link is not None:
            link.close()
        elif sock is not None:
            sock.close()
    if err:
        raise err
    return 0


def cmd_demo(args) -> int:
    """``offboard-fxt demo``: sitl-plant subprocess + the paper helix + table + figures."""
    from offboard_fxt.outputs import check_output_dir
    from offboard_fxt.runtime.rundir import RunDir
    from sitl_plant.impairments import parse_outage
    from sitl_plant.vehicle import parse_disturbance

    if args.out:
        check_output_dir(args.out)  # before the plant starts, not after the flight
    # the plant's own refusals of its options, in one line before it is started
    parse_disturbance(args.disturbance)
    if args.outage:
        parse_outage(args.outage)
    plan = _load_plan(args)  # a bad mission is an error before the plant starts
    with RunDir.claim(args.out, "demo", option="--out") as run:  # nothing flown: no folder left
        with _live_view(args, plan) as view:  # a missing SDK or a taken port: before the plant starts
            return _demo(args, plan, run.path, view)


@contextlib.contextmanager
def _live_view(args, plan):
    """The ``--foxglove`` live view while the flight lasts (None without the option)."""
    from offboard_fxt.runtime import live

    view = live.from_args(args, plan)
    if view is None:
        yield None
        return
    print(f"Foxglove live view: {view.url}", file=sys.stderr, flush=True)
    with view:
        yield view


def _demo(args, plan, out: Path, view=None) -> int:
    from offboard_fxt.runtime.plant_process import PlantProcess, free_port
    from offboard_fxt.runtime.plot import plot_log

    port, plant_port = free_port(), free_port()
    url = f"udpin://127.0.0.1:{port}"
    link = _make_link(url, args.backend, None)  # the runtime's port is ours before the plant starts
    plant_args = ["--speed", str(args.speed), "--autopilot", args.autopilot,
                  "--disturbance", args.disturbance, "--latency-ms", str(args.latency_ms),
                  "--jitter-ms", str(args.jitter_ms), "--loss", str(args.loss)]
    if args.outage:
        plant_args += ["--outage", args.outage]
    plant_args += ["--airframe", args.airframe]
    for flag, value in (("--estimate-noise", args.estimate_noise), ("--estimate-delay-ms", args.estimate_delay_ms)):
        if value is not None:
            plant_args += [flag, str(value)]
    print(f"starting sitl-plant (x{args.speed:g}, {args.autopilot}, {args.airframe}, disturbance {args.disturbance}) "
          f"-> udp 127.0.0.1:{port}", file=sys.stderr)
    # PX4 SITL addressing: the plant binds its own port and sends to ours until we answer
    plant = PlantProcess(f"udp:{plant_port}:127.0.0.1:{port}", plant_args + ["--quiet"],
                         log_file=out / "plant.log")
    try:
        with plant:  # waits until the plant is up; its own error, if it exits, is the message
            summary, err, note = _fly(link, url, args, out, plan, view)
            died = plant.exited_early()
    finally:
        link.close()
    if died:
        print(f"offboard-fxt: {died}", file=sys.stderr)
    figs = []
    if (out / "flight.csv").exists():
        try:
            figs = plot_log(out, out / "figures")
        except UserError as exc:
            print(f"offboard-fxt: figures skipped: {exc}", file=sys.stderr)
        except OSError as exc:
            # a full disk cuts a figure short: none rather than a broken set
            import shutil

            shutil.rmtree(out / "figures", ignore_errors=True)
            print(f"offboard-fxt: figures skipped: {exc.strerror or exc}", file=sys.stderr)
    _report(summary, "demo", out, figs, note)
    if err:
        raise err
    return 0


def cmd_plot(args) -> int:
    """``offboard-fxt plot LOG --out DIR``."""
    from offboard_fxt.outputs import check_output_dir
    from offboard_fxt.runtime.plot import plot_log

    check_output_dir(args.out)

    files = plot_log(args.log, args.out)
    for f in files:
        print(f)
    return 0


def _common(p, mission_required: bool) -> None:
    if mission_required:
        # a real vehicle flies only what the user names: no default climb on whatever answers
        p.add_argument("--mission", required=True,
                       help="mission file (YAML, or QGroundControl .plan / WPL converted first)")
    else:
        p.add_argument("--mission", default=_default_mission(),
                       help="mission file (default: missions/paper_helix.yaml)")
    p.add_argument("--backend", choices=("pymavlink", "mavsdk"), default="pymavlink",
                   help="MAVLink library (mavsdk: PX4 only, no signing)")
    p.add_argument("--rate", type=RATE, default=50.0,
                   help="lowest setpoint rate in vehicle time [Hz] (10-250, default 50): a setpoint "
                        "goes out on every new state and the last one is repeated when this much "
                        "time passes without one, so the rate flown is the larger of this and the "
                        "state rate (30 Hz telemetry + --rate 20 gives 30 Hz)")
    p.add_argument("--hover-thrust", type=HOVER_THRUST, default=None,
                   help="override the airframe's normalized hover thrust")
    p.add_argument("--rate-feedforward", action="store_true",
                   help="send the body-rate feed-forward (type_mask 0) instead of type_mask 7")
    p.add_argument("--quiet", action="store_true", help="no live status line")
    p.add_argument("--vehicle", default=None, metavar="NAME|FILE",
                   help="fly as this vehicle instead of the mission's: a bundled vehicle (x500, "
                        "sih_quadx, sih_quadx_ekf2, arducopter_quad) or the vehicle.yaml of offboard-fxt identify "
                        "(gains: auto follow it; demo: default the --airframe)")
    from offboard_fxt.runtime import live

    live.add_arguments(p)


def register(subparsers) -> None:
    """Add ``fly``, ``demo`` and ``plot`` to the top-level parser."""
    p = subparsers.add_parser(
        "fly", help="fly a mission on a vehicle at a MAVLink URL",
        description="Fly a mission on a PX4 or ArduPilot vehicle (or a SITL) at a MAVLink URL: "
                    "wait for its heartbeat and estimate, stream setpoints, switch to offboard "
                    "(GUIDED_NOGPS), arm, fly the mission, land and disarm. Writes the flight log "
                    "and a summary. Ctrl-C lands; a second Ctrl-C holds and stops.")
    p.add_argument("url", help="e.g. udpin://0.0.0.0:14540, tcp://127.0.0.1:5760, serial:///dev/ttyACM0:57600")
    _common(p, mission_required=True)
    p.add_argument("--log", default=None, help="log directory (default runs/fly-<time>)")
    p.add_argument("--signing-key", default=None, help="MAVLink 2 signing key file (pymavlink backend)")
    p.set_defaults(func=cmd_fly)

    p = subparsers.add_parser(
        "demo", help="fly the paper helix on the bundled sitl-plant",
        description="Start the bundled sitl-plant on free loopback ports, fly a mission on it "
                    "(default: the paper's helix with the case-1 disturbance), print the metrics "
                    "table and write the flight log, summary and figures.")
    _common(p, mission_required=False)
    p.add_argument("--speed", type=SPEED, default=1.0, help="plant speed factor")
    p.add_argument("--latency-ms", type=LATENCY_MS, default=0.0, help="one-way link latency [ms]")
    p.add_argument("--jitter-ms", type=LATENCY_MS, default=0.0, help="latency jitter [ms]")
    p.add_argument("--loss", type=_probability, default=0.0, help="packet loss probability")
    p.add_argument("--outage", default=None, help="plant link blackout START:DURATION [s]")
    p.add_argument("--autopilot", choices=("px4", "ardupilot"), default="px4",
                   help="which autopilot the plant imitates (its modes, parameters and messages)")
    p.add_argument("--disturbance", default="case1", help="plant disturbance (default case1)")
    p.add_argument("--airframe", default="x500",
                   help="plant airframe: x500, sih_quadx, sih_quadx_ekf2, arducopter_quad, family:... "
                        "or a YAML file")
    p.add_argument("--estimate-noise", type=ESTIMATE_NOISE, default=None,
                   help="plant's reported velocity noise [m/s]")
    p.add_argument("--estimate-delay-ms", type=ESTIMATE_DELAY_MS, default=None,
                   help="plant's estimate delay [ms]")
    p.add_argument("--out", default=None, help="output directory (default runs/demo-<time>)")
    p.set_defaults(func=cmd_demo)

    p = subparsers.add_parser("plot", help="figures of a flight log",
                              description="Draw the tracking, error, observer, command, attitude, "
                                          "link and phase figures of a flight log (PNG).")
    p.add_argument("log", help="flight.csv, flight.mcap or their directory")
    p.add_argument("--out", required=True, help="output directory")
    p.set_defaults(func=cmd_plot)
