"""``sitl-plant``: a MAVLink quadrotor that answers like PX4 (or ArduPilot) SITL.

Runs until Ctrl-C, printing one status line (mode, armed, position, message rates). A bad flag
or file is one error line and exit code 2.
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys

from offboard_fxt.cliargs import Number, seed
from offboard_fxt.cliargs import port as _port
from offboard_fxt.cliargs import probability as _probability
from offboard_fxt.errors import UserError
from sitl_plant.airframe import ESTIMATE_NOISE_MAX_M_S, REPORT_DELAY_MAX_S
from sitl_plant.clock import SPEED_MAX, SPEED_MIN
from sitl_plant.impairments import LATENCY_MAX_MS

SPEED = Number(SPEED_MIN, SPEED_MAX)
"""``--speed``: the plant's speed factor range (``offboard-fxt demo --speed`` takes the same)."""
LATENCY_MS = Number(0.0, LATENCY_MAX_MS, unit="ms")
"""``--latency-ms`` / ``--jitter-ms`` (and the demo's)."""
ESTIMATE_NOISE = Number(0.0, ESTIMATE_NOISE_MAX_M_S, unit="m/s")
"""``--estimate-noise`` (and the demo's)."""
ESTIMATE_DELAY_MS = Number(0.0, REPORT_DELAY_MAX_S * 1000.0, unit="ms")
"""``--estimate-delay-ms`` (and the demo's)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``sitl-plant`` argument parser."""
    p = _Parser(prog="sitl-plant", description=__doc__.splitlines()[0].replace("``", ""))
    p.add_argument("--mavlink", metavar="URL",
                   help="link: udpin:HOST:PORT, udpout:HOST:PORT, udp:LOCAL:RHOST:RPORT, "
                        "tcpin:HOST:PORT or /dev/ttyX:BAUD (default: PX4 style, bind --port, "
                        "send to 127.0.0.1:--remote-port)")
    p.add_argument("--port", type=_port, default=None, help="local UDP port (default 14580)")
    p.add_argument("--remote-port", type=_port, default=None,
                   help="UDP port the plant sends to until a peer answers (default 14540)")
    p.add_argument("--autopilot", choices=("px4", "ardupilot"), default="px4",
                   help="the autopilot it answers as: modes, messages and offboard rules (default px4)")
    p.add_argument("--airframe", default="x500", metavar="NAME",
                   help="bundled airframe name (x500, sih_quadx, sih_quadx_ekf2, arducopter_quad, "
                        "family:...) or YAML file")
    p.add_argument("--estimate-noise", type=ESTIMATE_NOISE, default=None, metavar="M_S",
                   help="reported velocity noise [m/s] (residual std after a 1 s local fit, as "
                        "a log shows it); the other estimate terms scale with it (0: none; "
                        "default: the airframe's estimate section)")
    p.add_argument("--estimate-delay-ms", type=ESTIMATE_DELAY_MS, default=None, metavar="MS",
                   help="estimator + telemetry delay of the reported state [ms] (default: the airframe's)")
    p.add_argument("--speed", type=SPEED, default=1.0,
                   help=f"plant seconds per wall second ({SPEED_MIN:g}-{SPEED_MAX:g})")
    p.add_argument("--disturbance", default="none",
                   help="none, case1, case2 or wind:N,E,D[,GUST_STD] (m/s, NED)")
    p.add_argument("--seed", type=seed, default=1, help="seed of disturbances and impairments")
    p.add_argument("--latency-ms", type=LATENCY_MS, default=0.0, help="one-way latency, both directions")
    p.add_argument("--jitter-ms", type=LATENCY_MS, default=0.0, help="extra uniform delay 0..J, both directions")
    p.add_argument("--loss", type=_probability, default=0.0, help="drop probability, both directions")
    p.add_argument("--outage", action="append", default=[], metavar="S:D",
                   help="blackout from plant time S for D seconds (repeatable)")
    p.add_argument("--reorder", action="store_true", help="let jittered packets overtake")
    p.add_argument("--signing-key", metavar="FILE", help="MAVLink 2 signing: 32-byte key file "
                   "(raw, or 64 hex characters)")
    p.add_argument("--log", metavar="DIR", help="write truth.csv and setpoints.csv here")
    p.add_argument("--log-rate", type=Number(1.0, 1000.0, unit="Hz"), default=100.0,
                   help="truth rows per plant second (1-1000)")
    p.add_argument("--ready-after", type=Number(0.0, 600.0, unit="s"), default=4.5,
                   help="plant seconds after boot until the estimator is ready (PX4 v1.16: ~4.5)")
    p.add_argument("--z-offset", type=Number(-1000.0, 1000.0, unit="m"), default=0.0, metavar="M",
                   help="add M to the reported local z (PX4's z at rest is not 0); truth stays true")
    p.add_argument("--attitude-loop", choices=("px4", "fxt"), default="px4",
                   help="inner attitude controller")
    p.add_argument("--physics-hz", type=Number(500.0, 10000.0, unit="Hz"), default=1000.0,
                   help="physics step rate (500-10000: at least the 500 Hz rate loop)")
    p.add_argument("--duration", type=Number(0.0, 1e6, lo_open=True, unit="s"), default=None,
                   help="stop after this plant time [s]")
    p.add_argument("--quiet", action="store_true", help="no status line")
    p.add_argument("--log-level", choices=("debug", "info", "warning", "error"), default="warning",
                   help="diagnostics on stderr (the sitl_plant.* loggers) from this level on")
    return p


def read_signing_key(path: str) -> bytes:
    """Read a signing key file (the same formats and permission rule as the runtime's)."""
    from offboard_fxt.signing import load_signing_key

    return load_signing_key(path)


def fxt_attitude_law():
    """The paper's FxT attitude law (control-law.md eq (57), section 13 attitude gains) as an
    inner loop for :class:`~sitl_plant.vehicle.SimVehicle` (``--attitude-loop fxt``).

    This is the plant's one entry point that imports the controller under test: the law is the
    controller's, the plant only flies it. It is here, in the plant's command line, because a
    plant process is built here (``offboard-fxt`` starts ``sitl-plant`` as a subprocess and
    cannot hand it a Python callable).

    Per Euler channel (ZYX, NED/FRD) with the body rates used as Euler rates, as in the paper's
    model: ``e = angle - setpoint`` (yaw wrapped), ``e' = rate`` (the setpoint carries no
    derivatives), no disturbance estimate in the inner loop. The law is odd in ``(e, e')``, so
    it reads the same in FRD as in the paper's FLU.

    Returns
    -------
    callable
        ``law(q_ned_frd_wxyz, omega_frd_rad_s, q_sp_ned_frd_wxyz, inertia_kg_m2, dt_s)
        -> torque_frd_n_m`` (3,).

    Raises
    ------
    UserError
        If offboard_fxt's attitude law cannot be imported.
    """
    import numpy as np

    from sitl_plant.rotations import quat_to_euler_zyx, wrap_pi

    try:
        from offboard_fxt.control.attitude import attitude_torques
        from offboard_fxt.control.config import default_gains
        from offboard_fxt.control.functions import KIND_FXT
    except ImportError:
        raise UserError(
            "--attitude-loop fxt: the FxT attitude law (offboard_fxt.control.attitude) is not available"
        ) from None
    gains = default_gains("fxt", "attitude")
    g = np.array([gains.c1, gains.c2, gains.b, gains.delta, gains.k1, gains.k2, gains.br, gains.k3, gains.eps])
    zeros = np.zeros(3)
    f_buf, tau, s_out = np.zeros(3), np.zeros(3), np.zeros(3)

    def law(q, omega, q_sp, inertia, dt_s):
        att = np.array(quat_to_euler_zyx(q))
        ref = np.array(quat_to_euler_zyx(q_sp))
        ref[2] = att[2] - wrap_pi(att[2] - ref[2])
        attitude_torques(KIND_FXT, g, att, np.asarray(omega, dtype=float), ref, zeros, zeros, zeros,
                         inertia, f_buf, tau, s_out)
        return tau.copy()

    return law


def reporting_model(airframe, noise_m_s: float | None, delay_ms: float | None):
    """The airframe's reporting model with the ``--estimate-noise`` / ``--estimate-delay-ms``
    overrides applied (None: keep the airframe's value).

    Raises
    ------
    UserError
        If the delay is beyond what the plant keeps (``REPORT_DELAY_MAX_S``).
    """
    from sitl_plant.airframe import REPORT_DELAY_MAX_S

    if delay_ms is not None and delay_ms / 1000.0 > REPORT_DELAY_MAX_S:
        raise UserError(f"--estimate-delay-ms {delay_ms:g}: at most {REPORT_DELAY_MAX_S * 1000:g} ms")
    return airframe.estimate.scaled(
        noise=noise_m_s, delay_s=None if delay_ms is None else delay_ms / 1000.0
    )


def make_server(args):
    """Build the vehicle, commander, transport and server from parsed arguments."""
    from sitl_plant.airframe import load_airframe
    from sitl_plant.commander import Commander
    from sitl_plant.impairments import ImpairmentSpec, parse_outage
    from sitl_plant.params import ARDUPILOT_DEFAULTS, PX4_DEFAULTS, ParamStore
    from sitl_plant.server import MavlinkServer
    from sitl_plant.transport import LinkUrl, open_transport, parse_url
    from sitl_plant.truthlog import TruthLog
    from sitl_plant.vehicle import SimVehicle, parse_disturbance

    airframe = load_airframe(args.airframe)
    dist = parse_disturbance(args.disturbance)
    outages = tuple(parse_outage(o) for o in args.outage)
    if args.mavlink and (args.port or args.remote_port):
        raise UserError("--port/--remote-port apply to the default UDP link; do not combine with --mavlink")
    if args.mavlink:
        url = parse_url(args.mavlink)
    else:
        url = LinkUrl("px4udp", host="127.0.0.1", port=args.port or 14580,
                      remote_host="127.0.0.1", remote_port=args.remote_port or 14540)
    key = read_signing_key(args.signing_key) if args.signing_key else None
    defaults = PX4_DEFAULTS + (ARDUPILOT_DEFAULTS if args.autopilot == "ardupilot" else ())
    params = ParamStore(defaults, bytewise=args.autopilot == "px4")
    params.set("MPC_THR_HOVER", airframe.hover_thrust)
    estimate = reporting_model(airframe, args.estimate_noise, args.estimate_delay_ms)
    vehicle = SimVehicle(airframe, dist, args.seed, params=params, physics_hz=args.physics_hz,
                         attitude_law=fxt_attitude_law() if args.attitude_loop == "fxt" else None,
                         estimate=estimate)
    if args.autopilot == "ardupilot":
        from sitl_plant.commander import ArduCommander

        cmdr = ArduCommander(vehicle, ready_after_s=args.ready_after)
    else:
        cmdr = Commander(vehicle, ready_after_s=args.ready_after)
    imp = ImpairmentSpec(args.latency_ms / 1000.0, args.jitter_ms / 1000.0, args.loss, outages, args.reorder)
    log = TruthLog(args.log, args.log_rate) if args.log else None
    transport = open_transport(url)
    server = MavlinkServer(cmdr, transport, speed=args.speed, impair_in=imp, impair_out=imp,
                           seed=args.seed, signing_key=key, truth_log=log, status=not args.quiet,
                           z_offset_m=args.z_offset)
    return server, url


def setup_logging(level: str) -> logging.Handler:
    """Send the ``sitl_plant`` loggers' records from ``level`` on to stderr, one line each.

    Returns the handler (installed on the ``sitl_plant`` logger, which stops propagating, so a
    host program's root configuration does not print the lines twice).
    """
    logger = logging.getLogger("sitl_plant")
    for h in list(logger.handlers):
        if getattr(h, "_sitl_plant_cli", False):
            logger.removeHandler(h)
    handler = logging.StreamHandler(sys.stderr)
    handler._sitl_plant_cli = True
    handler.setFormatter(logging.Formatter("sitl-plant: %(levelname)s %(name)s: %(message)s"))
    logger.addHandler(handler)
    logger.setLevel(level.upper())
    logger.propagate = False
    return handler


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``sitl-plant``; returns the exit code."""
    args = build_parser().parse_args(argv)
    setup_logging(args.log_level)
    try:
        server, url = make_server(args)
    except UserError as exc:
        print(f"sitl-plant: error: {exc}", file=sys.stderr)
        return exc.exit_code
    signal.signal(signal.SIGTERM, lambda *_: server.stop())
    # A process started in the background by a non-interactive shell inherits SIGINT ignored;
    # the plant still stops on the SIGINT its parent sends (PlantProcess.stop sends it first).
    signal.signal(signal.SIGINT, signal.default_int_handler)
    if not args.quiet:
        print(f"sitl-plant: {args.autopilot} {server.vehicle.airframe.name} on {url}, speed x{args.speed:g}",
              file=sys.stderr, flush=True)
    try:
        server.run(duration_s=args.duration)
    finally:
        server.transport.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
