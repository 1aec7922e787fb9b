"""Fault-injection harness: a plant subprocess with its ground-truth log, an optional corrupting
UDP man-in-the-middle, the runtime flown in-process or as the ``offboard-fxt fly`` CLI, and the
checks every scenario shares (finite in-range setpoints, inside the geofence, held or landed,
complete readable logs).

Addressing (PX4 SITL style, as ``offboard-fxt demo``): the plant binds ``plant_port`` and sends to
``down_port``; without a proxy ``down_port`` is the runtime's own ``udpin`` port, with a proxy it is
the proxy's plant-facing socket, which forwards to the runtime and relays the answers back.
"""

from __future__ import annotations

import csv
import json
import math
import os
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")

import numpy as np  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mavlink2  # noqa: E402

from offboard_fxt.errors import FlightError  # noqa: E402
from offboard_fxt.link.pymavlink_link import PymavlinkLink  # noqa: E402
from offboard_fxt.mission.loader import load_mission  # noqa: E402
from offboard_fxt.runtime.flight import Flight  # noqa: E402
from offboard_fxt.runtime.flightlog import read_log  # noqa: E402
from offboard_fxt.runtime.plan import plan_from_mission  # noqa: E402
from offboard_fxt.runtime.plant_process import PlantProcess, free_port  # noqa: E402

MISSIONS = Path(__file__).parent / "missions"
REPO = Path(__file__).resolve().parents[2]

SPEED = float(os.environ.get("FAULTS_SPEED", "2"))
"""Plant speed of the fault flights. Measured on a 2-core machine at load ~8 (other jobs): a
nominal hover tracks with RMSE 0.04 m at x2 but 0.44 m at x3 and reaches the 1.5 m abort limit at
x5, because the plant falls behind its clock. x2 keeps nominal flights well inside the limits;
set FAULTS_SPEED=5 on an idle machine for a faster suite."""

READY_AFTER = ["--ready-after", "1.0"]
"""Estimator ready 1 s after boot instead of PX4's 4.5 s: the faults under test come later."""

# Modes in which the plant flies itself safely (PX4 names as the plant reports them).
HELD_MODES = {"HOLD", "POSCTL", "ALTCTL", "LAND"}

# The fault missions' geofence (cylinder about the arming position, ENU): radius 4 m, z -0.5..8 m.
FENCE_RADIUS_M = 4.0
FENCE_MIN_Z_M, FENCE_MAX_Z_M = -0.5, 8.0


# --------------------------------------------------------------------------- plant logs
def read_truth(plant_log_dir: Path) -> dict[str, np.ndarray]:
    """``truth.csv`` as columns (mode as strings, the rest float)."""
    with open(plant_log_dir / "truth.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    out: dict[str, np.ndarray] = {}
    if not rows:
        return out
    for k in rows[0]:
        vals = [r[k] for r in rows if r[k] is not None]
        out[k] = np.array(vals, dtype=object) if k == "mode" else np.array([float(v) for v in vals])
    return out


def read_setpoints(plant_log_dir: Path) -> list[dict]:
    """``setpoints.csv`` rows (numbers as float, ``msg`` as string)."""
    with open(plant_log_dir / "setpoints.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return [{k: (v if k == "msg" else float(v)) for k, v in r.items()} for r in rows]


def setpoint_violations(rows: list[dict]) -> list[str]:
    """Every received SET_ATTITUDE_TARGET that is non-finite or out of range.

    In range means: normalized thrust in [0, 1]; the quaternion unit length within 1e-3 (the
    encoder normalizes in float64 and the wire carries float32, ~1e-7); body rates finite.
    """
    bad = []
    for r in rows:
        if r["msg"] != "SET_ATTITUDE_TARGET":
            continue
        vals = [r[k] for k in ("qw", "qx", "qy", "qz", "roll_rate_rad_s", "pitch_rate_rad_s",
                               "yaw_rate_rad_s", "thrust")]
        if not all(math.isfinite(v) for v in vals):
            bad.append(f"t={r['t_s']}: non-finite {vals}")
            continue
        qn = math.sqrt(sum(v * v for v in vals[:4]))
        if abs(qn - 1.0) > 1e-3 or not 0.0 <= r["thrust"] <= 1.0:
            bad.append(f"t={r['t_s']}: |q|={qn:.6f} thrust={r['thrust']}")
    return bad


FAULT_AFTER_ARM_S = 4.0
"""Proxy-injected faults start this long after arming (plant seconds): the 1 m take-off at
0.5 m/s is over by then and the vehicle hovers."""


def in_fault_window(tap, duration_s: float, after_arm_s: float = FAULT_AFTER_ARM_S) -> bool:
    """True while ``tap`` lies in [arming + after_arm_s, ... + duration_s) of plant time."""
    t0 = tap.t_armed_s + after_arm_s
    return math.isfinite(t0) and t0 <= tap.t_vehicle_s < t0 + duration_s


# --------------------------------------------------------------------------- proxy
@dataclass
class Tap:
    """What a proxy hook sees of one message, and how it answers.

    A hook returns a list of raw packets to forward instead of ``raw`` (``[]`` drops it,
    ``[raw, raw]`` duplicates it), or None to forward it unchanged.
    """

    msg: object
    raw: bytes
    t_vehicle_s: float
    armed: bool
    t_armed_s: float


class MavProxy:
    """UDP man-in-the-middle between the plant and the runtime that forwards, drops, delays,
    duplicates or corrupts MAVLink messages, and records everything it forwards upstream.

    Parameters
    ----------
    runtime_port : int
        The runtime's ``udpin`` port on 127.0.0.1.
    down, up : callable (Tap) -> list of bytes or None, optional
        Hooks for plant -> runtime and runtime -> plant messages.
    """

    def __init__(self, runtime_port: int, down: Callable | None = None, up: Callable | None = None):
        self.runtime_addr = ("127.0.0.1", runtime_port)
        self.plant_addr: tuple[str, int] | None = None
        self.a = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # faces the plant
        self.a.bind(("127.0.0.1", 0))
        self.b = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # faces the runtime
        self.b.bind(("127.0.0.1", 0))
        self.port = self.a.getsockname()[1]
        self.down_hook, self.up_hook = down, up
        self._pd = mavlink2.MAVLink(None)
        self._pd.robust_parsing = True
        self._pu = mavlink2.MAVLink(None)
        self._pu.robust_parsing = True
        self._enc = mavlink2.MAVLink(None)
        self.t_vehicle_s = math.nan
        self.armed = False
        self.t_armed_s = math.nan
        self.mode = -1
        self.uplink: list[tuple[float, object]] = []  # (vehicle time, message) as forwarded
        self.events: list[tuple[float, str]] = []
        self._delayed: list[tuple[float, socket.socket, tuple, bytes]] = []
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._t = threading.Thread(target=self._run, daemon=True)

    def start(self) -> MavProxy:
        self._t.start()
        return self

    def close(self) -> None:
        self._stop.set()
        self._t.join(2)
        self.a.close()
        self.b.close()

    def encode(self, msg, src_system: int | None = None, src_component: int | None = None) -> bytes:
        """Pack a (possibly modified) message with its original or the given source ids."""
        with self._lock:
            self._enc.srcSystem = src_system if src_system is not None else msg.get_srcSystem()
            self._enc.srcComponent = src_component if src_component is not None else msg.get_srcComponent()
            return bytes(msg.pack(self._enc))

    def inject_up(self, msg, src_system: int, src_component: int) -> None:
        """Send a message to the plant as if from another node on the link."""
        if self.plant_addr is not None:
            self.a.sendto(self.encode(msg, src_system, src_component), self.plant_addr)

    def inject_down(self, msg, src_system: int = 1, src_component: int = 1) -> None:
        """Send a message to the runtime as if from the vehicle (or another node)."""
        self.b.sendto(self.encode(msg, src_system, src_component), self.runtime_addr)

    def delay(self, sock_dir: str, raw: bytes, wall_delay_s: float) -> None:
        """Forward ``raw`` later (``down`` or ``up``)."""
        sock, addr = (self.b, self.runtime_addr) if sock_dir == "down" else (self.a, self.plant_addr)
        self._delayed.append((time.monotonic() + wall_delay_s, sock, addr, raw))

    def _observe_down(self, m) -> None:
        typ = m.get_type()
        if typ in ("ATTITUDE", "LOCAL_POSITION_NED", "ATTITUDE_QUATERNION"):
            self.t_vehicle_s = m.time_boot_ms * 1e-3
        elif typ == "HEARTBEAT" and m.get_srcComponent() == 1:
            armed = bool(m.base_mode & 128)
            if armed and not self.armed:
                self.t_armed_s = self.t_vehicle_s
                self.events.append((self.t_vehicle_s, "armed"))
            self.armed = armed
            self.mode = m.custom_mode

    def _handle(self, data: bytes, parser, hook, sock, addr, downlink: bool) -> None:
        try:
            msgs = parser.parse_buffer(data) or []
        except Exception:  # noqa: BLE001 - garbage is forwarded as garbage
            msgs = []
        if not msgs:
            sock.sendto(data, addr)
            return
        for m in msgs:
            if m.get_type() == "BAD_DATA":
                continue
            raw = bytes(m.get_msgbuf())
            if downlink:
                self._observe_down(m)
            out = None
            if hook is not None:
                out = hook(Tap(m, raw, self.t_vehicle_s, self.armed, self.t_armed_s))
            if out is None:
                out = [raw]
            if not downlink and out:
                self.uplink.append((self.t_vehicle_s, m))
            for pkt in out:
                sock.sendto(pkt, addr)

    def _run(self) -> None:
        import select

        while not self._stop.is_set():
            try:
                r, _, _ = select.select([self.a, self.b], [], [], 0.005)
            except (OSError, ValueError):
                return
            now = time.monotonic()
            if self._delayed:
                due = [d for d in self._delayed if d[0] <= now]
                self._delayed = [d for d in self._delayed if d[0] > now]
                for _, sock, addr, raw in due:
                    if addr is not None:
                        sock.sendto(raw, addr)
            for s in r:
                try:
                    data, addr = s.recvfrom(65536)
                except OSError:
                    continue
                if s is self.a:
                    self.plant_addr = addr
                    self._handle(data, self._pd, self.down_hook, self.b, self.runtime_addr, True)
                elif self.plant_addr is not None:
                    self._handle(data, self._pu, self.up_hook, self.a, self.plant_addr, False)


# --------------------------------------------------------------------------- flights
@dataclass
class FlightResult:
    """Everything a scenario checks after a flight."""

    summary: dict
    error: str | None
    log_dir: Path
    plant_dir: Path
    truth: dict[str, np.ndarray]
    setpoints: list[dict]
    proxy: MavProxy | None = None
    extra: dict = field(default_factory=dict)

    def modes_after(self, t_s: float) -> list[str]:
        """Distinct plant modes after plant time ``t_s``, in order."""
        out: list[str] = []
        for tt, m in zip(self.truth["t_s"], self.truth["mode"], strict=True):
            if tt >= t_s and (not out or out[-1] != m):
                out.append(m)
        return out

    def first_time(self, t_from_s: float, pred) -> float:
        """First plant time >= ``t_from_s`` whose truth row satisfies ``pred(i)`` (NaN if none)."""
        t = self.truth["t_s"]
        for i in np.nonzero(t >= t_from_s)[0]:
            if pred(i):
                return float(t[i])
        return math.nan


def settle(plant_dir: Path, timeout_s: float = 6.0) -> None:
    """After the runtime has gone, let the plant run until the vehicle is landed and disarmed or
    held and still (an autopilot failsafe may still be braking), at most ``timeout_s`` wall."""
    deadline = time.monotonic() + timeout_s
    time.sleep(0.3)
    while time.monotonic() < deadline:
        try:
            tr = read_truth(plant_dir)
        except (OSError, ValueError):
            tr = {}
        if tr and tr["t_s"].size > 50:
            last = tr["t_s"] >= tr["t_s"][-1] - 0.5
            v = np.sqrt(tr["vx_ned_m_s"][last] ** 2 + tr["vy_ned_m_s"][last] ** 2 + tr["vz_ned_m_s"][last] ** 2)
            landed = tr["armed"][-1] == 0 and tr["on_ground"][-1] == 1
            held = tr["mode"][-1] in HELD_MODES and float(np.max(v)) < 0.5
            if landed or held:
                return
        time.sleep(0.2)


def plant_urls(plant_port: int, down_port: int) -> str:
    return f"udp:{plant_port}:127.0.0.1:{down_port}"


def fly_inprocess(tmp_path: Path, mission: str = "hover.yaml", *, plant_args=(), speed: float = SPEED,
                  down: Callable | None = None, up: Callable | None = None, plan_edit=None,
                  during: Callable | None = None, link_kwargs: dict | None = None) -> FlightResult:
    """Fly ``mission`` with :class:`Flight` against a plant subprocess (optionally through a proxy).

    ``plan_edit(plan) -> plan`` may replace parts of the flight plan; ``during(ctx)`` runs in a
    thread while the flight runs (``ctx`` holds the plant, proxy and ports) for scenarios that
    act on the plant from outside.
    """
    plan = plan_from_mission(load_mission(str(MISSIONS / mission)))
    if plan_edit is not None:
        plan = plan_edit(plan)
    port, plant_port = free_port(), free_port()
    proxy = MavProxy(port, down, up).start() if (down or up or during) else None
    plant_dir = tmp_path / "plant"
    args = ["--speed", str(speed), "--quiet", "--log", str(plant_dir), *READY_AFTER, *plant_args]
    plant = PlantProcess(plant_urls(plant_port, proxy.port if proxy else port), args,
                         log_file=tmp_path / "plant.out")
    ctx = {"plant": plant, "proxy": proxy, "plant_port": plant_port, "port": port, "args": args,
           "tmp_path": tmp_path}
    err = None
    try:
        plant.start()
        link = PymavlinkLink(f"udpin://127.0.0.1:{port}", **(link_kwargs or {}))
        flight = Flight(link, plan, tmp_path / "log")
        th = None
        if during is not None:
            th = threading.Thread(target=during, args=(ctx,), daemon=True)
            th.start()
        try:
            summary = flight.run()
        except FlightError as exc:
            err = str(exc)
            summary = flight.summary()
        ctx["telemetry"] = link.telemetry
        if th is not None:
            th.join(30)
        settle(plant_dir)
    finally:
        ctx["plant"].stop()
        if proxy is not None:
            proxy.close()
    return FlightResult(summary, err, tmp_path / "log", plant_dir, read_truth(plant_dir),
                        read_setpoints(plant_dir), proxy, ctx)


def fly_cli(tmp_path: Path, mission: str = "hover.yaml", *, plant_args=(), speed: float = SPEED,
            down: Callable | None = None, up: Callable | None = None, extra_args=(),
            on_proc: Callable | None = None, timeout_s: float = 90.0, preexec_fn=None,
            wrap: tuple[str, ...] = ()) -> FlightResult:
    """Fly with ``offboard-fxt fly`` in a subprocess; ``on_proc(proc, proxy)`` may signal it;
    ``wrap``: a command line the fly command is appended to (``unshare ... sh -c ...``)."""
    port, plant_port = free_port(), free_port()
    proxy = MavProxy(port, down, up).start()
    plant_dir = tmp_path / "plant"
    args = ["--speed", str(speed), "--quiet", "--log", str(plant_dir), *READY_AFTER, *plant_args]
    plant = PlantProcess(plant_urls(plant_port, proxy.port), args, log_file=tmp_path / "plant.out")
    cmd = [*wrap, sys.executable, "-m", "offboard_fxt.cli", "fly", f"udpin://127.0.0.1:{port}",
           "--mission", str(MISSIONS / mission), "--log", str(tmp_path / "log"), "--quiet", *extra_args]
    env = dict(os.environ, PYTHONUNBUFFERED="1", MPLBACKEND="Agg")
    try:
        plant.start()
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                env=env, cwd=tmp_path, preexec_fn=preexec_fn)
        th = None
        if on_proc is not None:
            th = threading.Thread(target=on_proc, args=(proc, proxy), daemon=True)
            th.start()
        try:
            out, errtext = proc.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, errtext = proc.communicate()
            raise AssertionError(f"offboard-fxt fly hung for {timeout_s} s; stderr: {errtext[-2000:]}") from None
        if th is not None:
            th.join(10)
        settle(plant_dir)
    finally:
        plant.stop()
        proxy.close()
    summary_path = tmp_path / "log" / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    res = FlightResult(summary, None, tmp_path / "log", plant_dir, read_truth(plant_dir),
                       read_setpoints(plant_dir), proxy)
    res.extra.update(returncode=proc.returncode, stdout=out, stderr=errtext)
    return res


# --------------------------------------------------------------------------- shared checks
def assert_safe_outcome(res: FlightResult, *, expect_log: bool = True) -> None:
    """The checks every fault scenario shares.

    * nothing non-finite or out of range reached the plant (its received-setpoint log);
    * the true position never left the mission's geofence (relative to where the plant started);
    * the vehicle ended held (a mode in which the autopilot holds position) or landed/disarmed;
    * the flight log and summary exist and are readable; the error, if any, is one line.
    """
    bad = setpoint_violations(res.setpoints)
    assert not bad, f"{len(bad)} bad setpoints on the wire, first: {bad[:3]}"
    tr = res.truth
    assert tr, "empty plant truth log"
    x0, y0, z0 = tr["x_ned_m"][0], tr["y_ned_m"][0], tr["z_ned_m"][0]
    east, north, up = tr["y_ned_m"] - y0, tr["x_ned_m"] - x0, -(tr["z_ned_m"] - z0)
    r = np.hypot(east, north)
    assert float(np.max(r)) <= FENCE_RADIUS_M, f"left the fence radius: {np.max(r):.2f} m"
    assert FENCE_MIN_Z_M <= float(np.min(up)) and float(np.max(up)) <= FENCE_MAX_Z_M
    landed = tr["armed"][-1] == 0 and tr["on_ground"][-1] == 1
    held = tr["mode"][-1] in HELD_MODES and tr["armed"][-1] == 1
    # PX4 keeps the last offboard mode name once disarmed on the ground: landed covers it
    assert landed or held, (f"ended neither landed nor held: mode {tr['mode'][-1]}, "
                            f"armed {tr['armed'][-1]}, on_ground {tr['on_ground'][-1]}")
    if held:
        # held means still: the last second of truth shows the vehicle not drifting away
        last = tr["t_s"] >= tr["t_s"][-1] - 1.0
        v = np.sqrt(tr["vx_ned_m_s"][last] ** 2 + tr["vy_ned_m_s"][last] ** 2 + tr["vz_ned_m_s"][last] ** 2)
        assert float(np.max(v)) < 1.0, f"held but moving at {np.max(v):.2f} m/s"
    if res.error is not None:
        assert "\n" not in res.error and res.error.strip(), res.error
    if expect_log:
        cfg, cols = read_log(res.log_dir)
        assert cfg.get("mission"), "flight log header lost"
        assert cols["t_s"].size > 0
        s = json.loads((res.log_dir / "summary.json").read_text())
        assert s["final_phase"] in ("done", "failed")


def hold_time_after(res: FlightResult, t_fault_s: float) -> float:
    """Plant seconds from ``t_fault_s`` until the vehicle was in a holding or landing mode."""
    tr = res.truth
    t = res.first_time(t_fault_s, lambda i: tr["mode"][i] in HELD_MODES)
    return t - t_fault_s
