"""``offboard-fxt fly``, ``offboard-fxt demo`` and ``offboard-fxt plot``."""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

from offboard_fxt.cliargs import nonneg as _nonneg
from offboard_fxt.cliargs import positive as _positive
from offboard_fxt.cliargs import probability as _probability
from offboard_fxt.errors import ConfigError, UserError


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


def print_summary(summary: dict, title: str = "flight") -> None:
    """Metrics table of a flight summary (rich)."""
    from rich.console import Console
    from rich.table import Table

    tr, ln, hv = summary["tracking"], summary["link"], summary["hover_thrust"]
    tab = Table(title=f"offboard-fxt {title}: {summary['mission']}", show_lines=False)
    tab.add_column("metric")
    tab.add_column("value", justify="right")
    rows = [
        ("result", "OK" if summary["ok"] else f"FAILED: {summary['error']}"),
        ("final phase", summary["final_phase"]),
        ("take-off overshoot / RMSE / peak",
         " / ".join(_fmt(summary.get("takeoff", {}).get(k, math.nan), " m")
                    for k in ("overshoot_m", "rmse_m", "peak_m"))),
        ("tracking RMSE after takeoff", _fmt(tr["rmse_m"], " m")),
        ("peak position error", _fmt(tr["peak_m"], " m")),
        (f"settle time ({tr['settle_band_m']:g} m band)", _fmt(tr["settle_s"], " s")),
        ("tracked duration (vehicle time)", _fmt(tr["duration_s"], " s")),
        ("hover thrust configured / implied", f"{_fmt(hv['configured'])} / {_fmt(hv['implied_by_observer'])}"),
        ("state age p50 / p99", f"{_fmt(ln['state_age_ms']['p50'], ' ms')} / {_fmt(ln['state_age_ms']['p99'], ' ms')}"),
        ("state -> setpoint compute p50 / p99",
         f"{_fmt(ln['compute_ms']['p50'], ' ms')} / {_fmt(ln['compute_ms']['p99'], ' ms')}"),
        ("setpoint rate (vehicle time)", _fmt(ln["setpoint_rate_hz_vehicle_time"], " Hz")),
        ("link RTT p50 (TIMESYNC)", _fmt(ln["rtt_ms_p50"], " ms")),
        ("plant speed factor", _fmt(ln["speed_factor"])),
        ("saturated ticks", str(ln["saturated_ticks"])),
    ]
    for k, v in rows:
        tab.add_row(k, v)
    Console(stderr=False).print(tab)


def _load_plan(args):
    from offboard_fxt.mission.loader import load_mission
    from offboard_fxt.runtime.config import RuntimeConfig
    from offboard_fxt.runtime.plan import plan_from_mission

    mission = load_mission(str(args.mission))
    try:
        rc = RuntimeConfig(setpoint_rate_hz=args.rate, rate_feedforward=args.rate_feedforward)
    except ValueError as exc:
        raise UserError(f"--rate: {exc}") from exc
    try:
        return plan_from_mission(mission, rc, hover_thrust=args.hover_thrust)
    except ValueError as exc:
        raise ConfigError(str(args.mission), "", str(exc)) from exc


def _make_link(url: str, backend: str, signing_key: str | None):
    if backend == "mavsdk":
        if signing_key:
            raise UserError("--signing-key needs the pymavlink backend (MAVSDK cannot sign)")
        from offboard_fxt.link.mavsdk_link import MavsdkLink

        return MavsdkLink(url)
    from offboard_fxt.link.pymavlink_link import PymavlinkLink
    from offboard_fxt.signing import load_signing_key

    key = load_signing_key(signing_key) if signing_key else None
    return PymavlinkLink(url, signing_key=key)


def _run_dir(base: str | None, prefix: str) -> Path:
    if base:
        return Path(base)
    return Path("runs") / f"{prefix}-{time.strftime('%Y%m%d-%H%M%S')}"


def _fly(url: str, args, log_dir: Path) -> tuple[dict | None, str | None]:
    from offboard_fxt.errors import FlightError
    from offboard_fxt.runtime.flight import Flight

    plan = _load_plan(args)
    link = _make_link(url, args.backend, getattr(args, "signing_key", None))
    status = StatusLine(args.quiet)
    flight = Flight(link, plan, log_dir, status=status)
    err = None
    try:
        flight.run()
    except FlightError as exc:
        err = str(exc)
    finally:
        status.end()
    summary_path = log_dir / "summary.json"
    import json

    summary = json.loads(summary_path.read_text()) if summary_path.exists() else None
    return summary, err


# --------------------------------------------------------------------------- commands
def cmd_fly(args) -> int:
    """``offboard-fxt fly URL --mission FILE``."""
    from offboard_fxt.errors import FlightError
    from offboard_fxt.link.urls import parse_url

    parse_url(args.url)  # a bad URL is a one-line error before anything starts
    log_dir = _run_dir(args.log, "fly")
    summary, err = _fly(args.url, args, log_dir)
    if summary:
        print_summary(summary, "fly")
    print(f"log: {log_dir / 'flight.csv'}  summary: {log_dir / 'summary.json'}")
    if err:
        raise FlightError(err)
    return 0


def cmd_demo(args) -> int:
    """``offboard-fxt demo``: sitl-plant subprocess + the paper helix + table + figures."""
    from offboard_fxt.errors import FlightError
    from offboard_fxt.runtime.plant_process import PlantProcess, free_port
    from offboard_fxt.runtime.plot import plot_log

    out = _run_dir(args.out, "demo")
    port, plant_port = free_port(), free_port()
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
    with PlantProcess(f"udp:{plant_port}:127.0.0.1:{port}", plant_args + ["--quiet"],
                      log_file=out / "plant.log"):
        summary, err = _fly(f"udpin://127.0.0.1:{port}", args, out)
    figs = []
    if (out / "flight.csv").exists():
        try:
            figs = plot_log(out, out / "figures")
        except UserError as exc:
            print(f"offboard-fxt: figures skipped: {exc}", file=sys.stderr)
    if summary:
        print_summary(summary, "demo")
    print(f"log: {out / 'flight.csv'}  summary: {out / 'summary.json'}  figures: {len(figs)} in {out / 'figures'}")
    if err:
        raise FlightError(err)
    return 0


def cmd_plot(args) -> int:
    """``offboard-fxt plot LOG --out DIR``."""
    from offboard_fxt.runtime.plot import plot_log

    files = plot_log(args.log, args.out)
    for f in files:
        print(f)
    return 0


def _common(p) -> None:
    p.add_argument("--mission", default=_default_mission(), help="mission file (YAML)")
    p.add_argument("--backend", choices=("pymavlink", "mavsdk"), default="pymavlink",
                   help="MAVLink library (mavsdk: PX4 only, no signing)")
    p.add_argument("--rate", type=_positive, default=50.0,
                   help="setpoint stream rate in vehicle time [Hz] (>= 10, default 50)")
    p.add_argument("--hover-thrust", type=_positive, default=None,
                   help="override the airframe's normalized hover thrust")
    p.add_argument("--rate-feedforward", action="store_true",
                   help="send the body-rate feed-forward (type_mask 0) instead of type_mask 7")
    p.add_argument("--quiet", action="store_true", help="no live status line")


def register(subparsers) -> None:
    """Add ``fly``, ``demo`` and ``plot`` to the top-level parser."""
    p = subparsers.add_parser("fly", help="fly a mission on a vehicle at a MAVLink URL")
    p.add_argument("url", help="e.g. udpin://0.0.0.0:14540, tcp://127.0.0.1:5760, serial:///dev/ttyACM0:57600")
    _common(p)
    p.add_argument("--log", default=None, help="log directory (default runs/fly-<time>)")
    p.add_argument("--signing-key", default=None, help="MAVLink 2 signing key file (pymavlink backend)")
    p.set_defaults(func=cmd_fly)

    p = subparsers.add_parser("demo", help="fly the paper helix on the bundled sitl-plant")
    _common(p)
    p.add_argument("--speed", type=_positive, default=1.0, help="plant speed factor (default 1)")
    p.add_argument("--latency-ms", type=_nonneg, default=0.0, help="one-way link latency [ms]")
    p.add_argument("--jitter-ms", type=_nonneg, default=0.0, help="latency jitter [ms]")
    p.add_argument("--loss", type=_probability, default=0.0, help="packet loss probability")
    p.add_argument("--outage", default=None, help="plant link blackout START:DURATION [s]")
    p.add_argument("--autopilot", choices=("px4", "ardupilot"), default="px4")
    p.add_argument("--disturbance", default="case1", help="plant disturbance (default case1)")
    p.add_argument("--airframe", default="x500",
                   help="plant airframe: x500, sih_quadx, arducopter_quad, family:... or a YAML file")
    p.add_argument("--estimate-noise", type=_nonneg, default=None, help="plant's reported velocity noise [m/s]")
    p.add_argument("--estimate-delay-ms", type=_nonneg, default=None, help="plant's estimate delay [ms]")
    p.add_argument("--out", default=None, help="output directory (default runs/demo-<time>)")
    p.set_defaults(func=cmd_demo)

    p = subparsers.add_parser("plot", help="figures of a flight log")
    p.add_argument("log", help="flight.csv or its directory")
    p.add_argument("--out", required=True, help="output directory")
    p.set_defaults(func=cmd_plot)
