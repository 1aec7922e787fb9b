"""Robustness benchmark: the airframe family, before and after the robust loop, one table and one JSON.

For each airframe (x500, PX4 SIH quadx, ArduCopter-like with the ArduPilot dialect, the plant's
generated ``family:lag=0.08`` (SIH quadx with 80 ms motors) and ``family:tw=1.6`` (SIH quadx with
thrust-to-weight 1.6)), the shipped missions (default: the helix only) with the case-1
disturbance, two configurations:

* ``before``  today's behaviour, pinned by ``tests/plant/missions/paper_helix_legacy.yaml``: the
              x500 vehicle section on every airframe, the soft FxT set, the paper's observer, no
              loop options (other missions: their segments with that controller and vehicle);
* ``after``   the mission as shipped with the airframe's own vehicle section (the bundled vehicle
              file ``offboard_fxt/examples/vehicles/NAME.yaml``; for the generated members the
              plant airframe's mass, gravity, hover thrust, thrust limit and motor lag, the
              attitude time constant of :data:`FAMILY` and the reporting model's velocity and
              position noise) and ``gains: auto`` / ``observer: auto`` (the gain rule of
              ``offboard_fxt.control.tuning.flight_gains`` applied at load);

and per configuration the cases

* ``main``      completed, saturated ticks %, thrust-command std during tracking (% of hover),
                spectrum peak check of the thrust and tilt commands (no peak above 1 Hz more than
                10 dB over its neighbourhood, Welch), RMSE after take-off, take-off overshoot /
                RMSE / peak;
* ``impaired``  20 ms latency each way + 2 % loss: RMSE and the ratio to ``main``;
* ``step1m``    a 1 m horizontal reference step right after the take-off, held 5-8 s (a saturated
                start from a 1 m error): k_hat max against its bound (if the observer has one),
                settles inside 0.1 m before the step ends?

plus once per airframe ``pid`` (the PX4-cascade baseline with the ``after`` vehicle section): its
RMSE, and each configuration's as a fraction of it.

Flights go over MAVLink against ``sitl-plant`` subprocesses at ``--speed`` (default 1: real
time), at most ``--jobs`` (default 2) at a time; ``--in-process`` flies the same plans on the
plant model through ``tests/control/harness.py`` (no sockets, fast; the airframe's reporting
model; ``impaired`` = 20 ms state + 20 ms setpoint delay, 2 % loss each way).

Usage::

    python scripts/bench_robust.py --out runs/bench_robust.json --markdown runs/bench_robust.md
    python scripts/bench_robust.py --in-process --airframes x500,sih_quadx          # a minute
    python scripts/bench_robust.py --missions figure8,square --cases main,pid --speed 4
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import dataclasses
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MAVLINK20", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

SHIPPED_MISSIONS = ("figure8", "paper_helix", "square", "waypoints")
DEFAULT_MISSIONS = ("paper_helix",)
CASES = ("main", "pid", "impaired", "step1m")
CONFIGS = ("before", "after")
LEGACY_MISSION = ROOT / "tests" / "plant" / "missions" / "paper_helix_legacy.yaml"
"""Today's configuration (pinned for the plant's signature test): the ``before`` column."""

# the spectrum check and its floors are the study's (one implementation)
from offboard_fxt.study.metrics import (  # noqa: E402
    SPECTRUM_MIN_HZ,
    SPECTRUM_NEIGHBOURHOOD_HZ,
    SPECTRUM_PEAK_DB,
    THRUST_PEAK_FLOOR_PCT_HOVER,
    TILT_PEAK_FLOOR_DEG,
    spectrum_peak,
)

STEP_M = 1.0
"""Size of the saturated-start reference step [m]."""
STEP_END_MARGIN_S = 0.5
"""The settling of the step is judged until this long before the reference returns [s]."""
STEP_HOLD_S = 8.0
"""How long the stepped reference is held before it returns to the mission's path [s]."""
SETTLE_BAND_M = 0.1
"""Band the error must stay inside for the step case to count as settled [m]."""

# targets (the "done when" list): checked per row by :func:`targets`
SAT_MAX_PCT = 1.0
THRUST_STD_MAX_PCT_HOVER = 5.0
RMSE_TIGHT_M = 0.02            # x500 and sih_quadx
RMSE_WORST_M = 0.05            # every airframe
RMSE_OVER_PID_MAX = 1.0 / 3.0
TAKEOFF_OVERSHOOT_MAX_M = 0.15
IMPAIRED_OVER_MAIN_MAX = 2.0
TIGHT_AIRFRAMES = ("x500", "sih_quadx")


@dataclasses.dataclass(frozen=True)
class Airframe:
    """One airframe of the family: what the plant flies and what its vehicle section says."""

    name: str
    plant: str            # sitl-plant --airframe value (bundled name or family: text)
    autopilot: str        # sitl-plant --autopilot / the dialect flown
    attitude_tau_s: float  # the autopilot's attitude loop: 63 % rise of a 5 deg tilt step [s]
    note: str = ""


# The attitude time constants are the 63 % rise of a 5 deg tilt step on the plant (x500 0.163 s,
# SIH quadx 0.175 s, ArduCopter-like 0.22 s, family:lag=0.08,tw=1.6 0.184 s). The family's rate
# loops are rescaled to sih_quadx's closed-loop dynamics whatever the thrust-to-weight, so
# family:tw=1.6 takes sih_quadx's 0.175 s and family:lag=0.08 the 80 ms member's 0.184 s.
FAMILY = {
    "x500": Airframe("x500", "x500", "px4", 0.16),
    "sih_quadx": Airframe("sih_quadx", "sih_quadx", "px4", 0.175),
    "arducopter_quad": Airframe("arducopter_quad", "arducopter_quad", "ardupilot", 0.22),
    "lag80": Airframe("lag80", "family:lag=0.08", "px4", 0.184, "SIH quadx, 80 ms motors"),
    "tw1.6": Airframe("tw1.6", "family:tw=1.6", "px4", 0.175, "SIH quadx, thrust-to-weight 1.6"),
}

OTHER_AIRFRAMES = {
    "sih_quadx_ekf2": Airframe("sih_quadx_ekf2", "sih_quadx_ekf2", "px4", 0.175,
                               "SIH quadx with EKF2's measured estimate error"),
    "lag80_ekf2": Airframe("lag80_ekf2", "family:lag=0.08,est=ekf2", "px4", 0.184,
                           "SIH quadx, 80 ms motors, EKF2's estimate error"),
    "tw1.6_ekf2": Airframe("tw1.6_ekf2", "family:tw=1.6,est=ekf2", "px4", 0.175,
                           "SIH quadx, thrust-to-weight 1.6, EKF2's estimate error"),
}
"""Bundled airframes outside the family that the take-off and hold benches also fly by name
(sih_quadx_ekf2 is sih_quadx with another reporting model: the same body, not another member;
lag80_ekf2 and tw1.6_ekf2 are those members with that reporting model)."""
AIRFRAMES = {**FAMILY, **OTHER_AIRFRAMES}
"""Every airframe a bench can fly by name."""


VEHICLES_DIR = ROOT / "offboard_fxt" / "examples" / "vehicles"
"""Controller-side vehicle files of the bundled airframes (``NAME.yaml``)."""


def vehicle_section(af: Airframe) -> dict:
    """The mission ``vehicle`` section a user of ``af`` writes: the bundled vehicle file when
    there is one (``airframe: NAME``), else the plant airframe's numbers (mass, gravity, hover
    thrust, thrust limit, motor lag), its attitude time constant and its reporting model's
    velocity and position noise figures."""
    if (VEHICLES_DIR / f"{af.name}.yaml").exists():
        return {"airframe": af.name, "max_tilt_deg": 35.0}
    from sitl_plant.airframe import load_airframe

    fr = load_airframe(af.plant)
    # the noise figures a 1 s local fit of the reported estimate measures (what identify gives)
    noise = fr.estimate.velocity_noise_m_s if fr.estimate is not None else 0.0
    pos_noise = fr.estimate.position_noise_m if fr.estimate is not None else 0.0
    return {"mass_kg": float(fr.mass_kg), "g_m_s2": float(fr.g_m_s2),
            "hover_thrust": float(fr.hover_thrust), "thrust_max_n": float(fr.max_thrust_n),
            "thrust_lag_s": 0.5 * (fr.motor_tau_up_s + fr.motor_tau_down_s),
            "attitude_tau_s": af.attitude_tau_s, "velocity_noise_m_s": round(max(0.02, noise), 4),
            "position_noise_m": round(pos_noise, 4), "max_tilt_deg": 35.0}


def _mission(mission: str) -> dict:
    return yaml.safe_load((ROOT / "offboard_fxt" / "examples" / "missions" / f"{mission}.yaml").read_text())


def mission_text(mission: str, af: Airframe, config: str, controller: str | None = None) -> str:
    """The YAML flown for (mission, airframe, configuration); ``controller`` replaces the
    controller (``pid``: its defaults) and flies the ``after`` vehicle section."""
    if config == "before" and controller is None:
        legacy = yaml.safe_load(LEGACY_MISSION.read_text())
        if mission == "paper_helix":
            data = legacy
        else:
            data = _mission(mission)
            data["vehicle"] = legacy["vehicle"]
            data["controller"], data["observer"] = legacy["controller"], legacy["observer"]
            data.pop("loop", None)
        return yaml.safe_dump(data, sort_keys=False)
    data = _mission(mission)
    data["vehicle"] = vehicle_section(af)
    if controller is not None:
        data["controller"] = {"name": controller}
        data.pop("observer", None)
        from offboard_fxt.control.config import controller_entry
        from offboard_fxt.control.vehicle import CONTROLLER_LOOP_KEYS

        if not controller_entry(controller).uses_loop:  # it keeps the step's take-off gate only
            data["loop"] = {k: v for k, v in (data.get("loop") or {}).items()
                            if k not in CONTROLLER_LOOP_KEYS}
    else:  # the gains and observer the loader derives from the vehicle section
        data["controller"] = {"name": "fxt", "gains": "auto"}
        data["observer"] = "auto"
    return yaml.safe_dump(data, sort_keys=False)


# ------------------------------------------------------------------------------------ one flight
def _plan(job: dict):
    from offboard_fxt.mission.loader import parse_mission_text
    from offboard_fxt.runtime.plan import plan_from_mission

    m = parse_mission_text(job["mission_yaml"], str(ROOT / "missions" / f"{job['mission']}.yaml"))
    plan = plan_from_mission(m)
    if job["case"] == "step1m":
        plan = dataclasses.replace(plan, make_trajectory=_stepped(plan.make_trajectory, plan.safety.geofence))
    return plan


class _Stepped:
    """The mission's trajectory with the reference moved ``STEP_M`` sideways (+-x, +-y) once the
    take-off ends, for up to ``STEP_HOLD_S`` (a saturated start from a 1 m error), keeping the
    moved path inside the geofence (see :meth:`_window`)."""

    def __init__(self, traj, fence):
        self._t = traj
        self.duration_s = traj.duration_s
        self.t_step_s = self._takeoff_end()
        self.t_end_s, d = self._window(fence)
        self.offset_enu_m = d * STEP_M

    def _takeoff_end(self) -> float:
        t = 0.0
        while t < self.duration_s and self._t.segment_at(t)[1] == "takeoff":
            t += 0.05
        return t

    def _window(self, fence) -> tuple[float, np.ndarray]:
        """End of the step and its direction: the longest hold (8 s, down to 5 s) and the most
        room beyond the step (50 %, 30 %, 15 %) for which the moved path stays in the fence."""
        dirs = [np.array(d, dtype=float) for d in ((1, 0, 0), (0, 1, 0), (-1, 0, 0), (0, -1, 0))]
        for hold in (STEP_HOLD_S, 7.0, 6.0, 5.0):
            t_end = min(self.duration_s, self.t_step_s + hold)
            if fence is None:
                return t_end, dirs[0]
            path = [np.asarray(self._t.sample(t).pos_enu_m) for t in np.arange(self.t_step_s, t_end, 0.2)]
            for reach in (1.5, 1.3, 1.15):
                for d in dirs:
                    if all(fence.contains(p + reach * STEP_M * d) for p in path):
                        return t_end, d
        raise ValueError("no horizontal 1 m step held 5 s keeps this mission inside its geofence")

    def segment_at(self, t_s):
        return self._t.segment_at(t_s)

    def time_at_rise(self, rise_m):
        # the step comes after the take-off, so the take-off's own time at a height holds
        return self._t.time_at_rise(rise_m)

    def landing_height_at(self, t_s):
        # the step is a horizontal move before the landing
        return self._t.landing_height_at(t_s)

    def sample(self, t_s):
        r = self._t.sample(t_s)
        if not self.t_step_s <= t_s < self.t_end_s:
            return r
        return dataclasses.replace(r, pos_enu_m=np.asarray(r.pos_enu_m) + self.offset_enu_m)


def _stepped(make, fence):
    return lambda yaw: _Stepped(make(yaw), fence)


def _series_from_log(log_dir: Path) -> dict:
    from offboard_fxt.runtime.flightlog import read_log

    _, c = read_log(log_dir)
    fly = np.isfinite(c["thrust_norm"])
    seg = np.array([s.split(":", 1)[-1] for s in c["segment"]], dtype=object)
    tilt = np.arccos(np.clip(np.cos(c["roll_cmd_rad"][fly]) * np.cos(c["pitch_cmd_rad"][fly]), -1.0, 1.0))
    return {"t_s": c["t_s"][fly], "thrust_norm": c["thrust_norm"][fly], "segment": seg[fly],
            "tilt_rad": tilt, "saturated": c["saturated"][fly] > 0.5,
            "err_m": np.sqrt(c["ex_m"][fly] ** 2 + c["ey_m"][fly] ** 2 + c["ez_m"][fly] ** 2),
            "khat": np.column_stack([c.get(k, np.full(fly.sum(), math.nan))[fly]
                                     for k in ("khat_x", "khat_y", "khat_z")])}


def _fly_in_process(job: dict, plan) -> tuple:
    """One flight through ``tests/control/harness.py`` (the plant and its reporting model)."""
    from sitl_plant.airframe import load_airframe
    from tests.control.harness import Impairments, fly

    imp = (Impairments(state_delay_s=0.02, setpoint_delay_s=0.02, loss=0.02)
           if job["case"] == "impaired" else Impairments())
    r = fly(plan, load_airframe(job["airframe"]["plant"]), imp, disturbance="case1")
    m, rec = r["metrics"], r["rec"]
    series = {"t_s": rec["t"], "thrust_norm": rec["thrust_norm"], "segment": rec["seg"],
              "tilt_rad": np.radians(rec["tilt_cmd"]), "saturated": rec["sat"].astype(bool),
              "err_m": rec["err"], "khat": np.asarray(rec["khat"], dtype=float).reshape(-1, 3)}
    ok = r["ended"] in ("end", "touchdown")
    tracking = {"rmse_m": m.get("rmse_after_takeoff_m", math.nan), "peak_m": m.get("peak_after_takeoff_m")}
    takeoff = {k: m.get(f"takeoff_{k}") for k in ("overshoot_m", "rmse_m", "peak_m")}
    return ok, None if ok else "stopped before the mission's end", tracking, takeoff, series


def _ports(base: int | None) -> tuple[int, int]:
    """Two free loopback UDP ports: any (``base`` None) or the first free pair from ``base``
    (a shared machine's port range), so concurrent flights and other users never collide."""
    import socket

    from offboard_fxt.runtime.plant_process import free_port

    if base is None:
        return free_port(), free_port()
    for p in range(base, base + 40, 2):
        try:
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as a, \
                 socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as b:
                a.bind(("127.0.0.1", p))
                b.bind(("127.0.0.1", p + 1))
            return p, p + 1
        except OSError:
            continue
    raise RuntimeError(f"no free UDP port pair in {base}-{base + 40}")


def fly_over_mavlink(plan, plant_args: list[str], out_dir: Path, port_base: int | None = None):
    """Fly ``plan`` over MAVLink against a ``sitl-plant`` subprocess started with
    ``plant_args``; the flight log goes to ``out_dir/log``, the plant's output to
    ``out_dir/plant.log``. Returns ``(summary, flight)`` (a failed flight's summary too)."""
    from offboard_fxt.errors import FlightError
    from offboard_fxt.link.pymavlink_link import PymavlinkLink
    from offboard_fxt.runtime.flight import Flight
    from offboard_fxt.runtime.plant_process import PlantProcess

    port, plant_port = _ports(port_base)
    with PlantProcess(f"udp:{plant_port}:127.0.0.1:{port}", plant_args, log_file=out_dir / "plant.log"):
        flight = Flight(PymavlinkLink(f"udpin://127.0.0.1:{port}"), plan, out_dir / "log")
        try:
            summary = flight.run()
        except FlightError:
            summary = flight.summary()
    return summary, flight


def fly_job(job: dict) -> dict:
    """Fly one job (in a worker process); returns the metrics of the case."""
    plan = _plan(job)
    af = job["airframe"]
    t0 = time.monotonic()
    tmp = None
    if job["in_process"]:
        ok, error, tracking, takeoff, series = _fly_in_process(job, plan)
    else:
        tmp = Path(job["log_root"]) / f"{job['config']}_{af['name']}_{job['mission']}_{job['case']}"
        tmp.mkdir(parents=True, exist_ok=True)
        (tmp / "mission.yaml").write_text(job["mission_yaml"])
        args = ["--speed", str(job["speed"]), "--quiet", "--airframe", af["plant"], "--autopilot",
                af["autopilot"], "--disturbance", "case1", "--seed", "1"]
        if job["case"] == "impaired":
            args += ["--latency-ms", "20", "--loss", "0.02"]
        s = fly_over_mavlink(plan, args, tmp, job.get("port_base"))[0]
        ok, error = bool(s["ok"]), s["error"]
        tracking, takeoff = s["tracking"], s.get("takeoff", {})
        series = _series_from_log(tmp / "log")
    out = {"mission": job["mission"], "airframe": af["name"], "case": job["case"],
           "config": job["config"], "controller": job["controller"], "completed": ok, "error": error,
           "rmse_m": tracking.get("rmse_m", math.nan), "peak_m": tracking.get("peak_m", math.nan),
           "takeoff": takeoff, "wall_s": time.monotonic() - t0,
           "log_dir": None if tmp is None else str(tmp / "log"),
           "hover_thrust": plan.thrust.hover_thrust}
    out.update(series_metrics(series, plan.thrust.hover_thrust))
    if job["case"] == "step1m":
        out.update(step_metrics(series, plan))
    return out


# ------------------------------------------------------------------------------------ metrics
def _tracking_mask(seg) -> np.ndarray:
    seg = np.asarray(seg, dtype=object)
    idx = np.nonzero(seg == "takeoff")[0]
    mask = np.zeros(seg.size, dtype=bool)
    mask[(idx[-1] + 1 if idx.size else 0):] = True
    return mask & (seg != "land")


def series_metrics(s: dict, hover_thrust: float) -> dict:
    """Saturated %, thrust std % hover during tracking and the spectrum checks."""
    n = s["t_s"].size
    track = _tracking_mask(s["segment"])
    thr = s["thrust_norm"][track]
    tilt = np.asarray(s["tilt_rad"])[track]
    sp_thr = spectrum_peak(s["t_s"][track], thr, floor_rms=THRUST_PEAK_FLOOR_PCT_HOVER / 100 * hover_thrust)
    sp_tilt = spectrum_peak(s["t_s"][track], tilt, floor_rms=math.radians(TILT_PEAK_FLOOR_DEG))
    worst = max(sp_thr["excess_db"], sp_tilt["excess_db"])
    return {
        "ticks": int(n),
        "saturated_pct": float(100.0 * np.mean(s["saturated"])) if n else math.nan,
        "thrust_std_pct_hover": float(100.0 * np.std(thr) / hover_thrust) if thr.size else math.nan,
        "spectrum_thrust": sp_thr, "spectrum_tilt": sp_tilt,
        "spectrum_ok": bool(not math.isnan(worst) and worst <= SPECTRUM_PEAK_DB),
        # largest counted excess [dB]; None when no bin is above the amplitude floor
        "spectrum_peak_db": worst if math.isfinite(worst) else None,
    }


def step_metrics(s: dict, plan) -> dict:
    """k_hat maximum against the observer's bound (if it has one) and whether the step settled."""
    t, e = s["t_s"], s["err_m"]
    traj = plan.make_trajectory(0.0)
    track = _tracking_mask(s["segment"])
    tt = t - t[0]
    # the log's first tick is within a tick of the trajectory's start: judge up to
    # STEP_END_MARGIN_S before the reference steps back, so that return is never counted
    after = track & (tt >= traj.t_step_s) & (tt < traj.t_end_s - STEP_END_MARGIN_S)
    khat = s["khat"][after] if after.any() else s["khat"][:0]
    params = plan.config.get("observer")
    bound = None
    if isinstance(params, dict):
        bound = params.get("khat_max") or params.get("k_max")
    kmax = float(np.nanmax(khat)) if khat.size and np.isfinite(khat).any() else math.nan
    ea = e[after]
    outside = np.nonzero(ea > SETTLE_BAND_M)[0]
    settled = bool(ea.size and (outside.size == 0 or outside[-1] < ea.size - 1))
    settle_s = (float(tt[after][outside[-1] + 1] - tt[after][0]) if settled and outside.size else
                (0.0 if settled else math.nan))
    return {"step_hold_s": traj.t_end_s - traj.t_step_s, "step_dir_enu": traj.offset_enu_m.tolist(),
            "khat_max": kmax, "khat_bound": bound,
            "khat_under_bound": (None if bound is None or not math.isfinite(kmax) else bool(kmax <= bound)),
            "step_settled": settled, "step_settle_s": settle_s}


# ------------------------------------------------------------------------------------ driver
def build_jobs(args) -> list[dict]:
    """Every flight: per airframe and mission, each configuration's non-pid cases, and pid once."""
    jobs = []
    for af_name in args.airframes:
        af = FAMILY[af_name]
        for mission in args.missions:
            for case in args.cases:
                for config in (["after"] if case == "pid" else args.configs):
                    controller = "pid" if case == "pid" else None
                    jobs.append({"mission": mission, "case": case, "config": config,
                                 "controller": controller or "fxt",
                                 "airframe": dataclasses.asdict(af), "speed": args.speed,
                                 "in_process": args.in_process, "log_root": args.logs,
                                 "mission_yaml": mission_text(mission, af, config, controller)})
    return jobs


def _ratio(a: dict | None, b: dict | None) -> float:
    """RMSE of ``a`` over RMSE of ``b`` (NaN when either is missing, failed or zero)."""
    x = (a or {}).get("rmse_m")
    y = (b or {}).get("rmse_m")
    if x is None or y is None or not (math.isfinite(x) and math.isfinite(y)) or y <= 0:
        return math.nan
    return x / y


def summarise(results: list[dict]) -> list[dict]:
    """One row per (config, airframe, mission): the cases side by side (``pid``, flown once per
    airframe and mission, in every configuration's row), and the targets checked."""
    rows: dict[tuple, dict] = {}
    pid: dict[tuple, dict] = {}
    for r in results:
        if r["case"] == "pid":
            pid[(r["airframe"], r["mission"])] = r
            continue
        key = (r["config"], r["airframe"], r["mission"])
        rows.setdefault(key, {"config": key[0], "airframe": key[1], "mission": key[2]})[r["case"]] = r
    for af, mission in pid:
        if not any(k[1:] == (af, mission) for k in rows):
            rows[("after", af, mission)] = {"config": "after", "airframe": af, "mission": mission}
    out = []
    for row in rows.values():
        row["pid"] = pid.get((row["airframe"], row["mission"]))
        m, p, i, st = (row.get(c) for c in CASES)
        if m is not None:
            row["rmse_over_pid"] = _ratio(m, p)
            row["impaired_over_main"] = _ratio(i, m)
        row["targets"] = targets(row)
        out.append(row)
    return out


def targets(row: dict) -> dict:
    """Each target of the benchmark: True (met), False (missed) or None (not flown)."""
    m, _, i, st = (row.get(c) or {} for c in CASES)

    def fin(v):
        return v is not None and isinstance(v, (int, float)) and math.isfinite(v)

    out: dict = {}
    if m:
        rmse = m.get("rmse_m")
        lim = RMSE_TIGHT_M if row["airframe"] in TIGHT_AIRFRAMES else RMSE_WORST_M
        to = (m.get("takeoff") or {}).get("overshoot_m")
        out.update({
            "completed": bool(m.get("completed")),
            "saturated": fin(m.get("saturated_pct")) and m["saturated_pct"] < SAT_MAX_PCT,
            "thrust_std": fin(m.get("thrust_std_pct_hover")) and m["thrust_std_pct_hover"] < THRUST_STD_MAX_PCT_HOVER,
            "spectrum": bool(m.get("spectrum_ok")),
            "rmse": fin(rmse) and rmse <= lim,
            "takeoff_overshoot": fin(to) and to < TAKEOFF_OVERSHOOT_MAX_M,
        })
        r = row.get("rmse_over_pid")
        out["rmse_over_pid"] = (fin(r) and r <= RMSE_OVER_PID_MAX) if row.get("pid") else None
    if i:
        r = row.get("impaired_over_main")
        out["impaired"] = bool(i.get("completed")) and fin(r) and r <= IMPAIRED_OVER_MAIN_MAX
    if st:
        under = st.get("khat_under_bound")
        out["step1m"] = bool(st.get("completed")) and bool(st.get("step_settled")) and under is not False
    return out


def _f(v, fmt="{:.3f}"):
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    if isinstance(v, float) and math.isnan(v):
        return "-"
    if v == -math.inf:
        return "none"  # no bin above the amplitude floor
    return fmt.format(v)


def print_table(rows: list[dict]) -> None:
    from rich.console import Console
    from rich.table import Table

    tab = Table(title="bench_robust: shipped missions, case-1 disturbance")
    for col in ("config", "airframe", "mission", "done", "sat %", "thr std %hov", "peak dB",
                "RMSE m", "TO over m", "TO RMSE m", "TO peak m", "pid RMSE m", "/pid",
                "20ms+2% RMSE", "/clean", "khat max", "bound", "settled"):
        tab.add_column(col, justify="right")
    for r in rows:
        m, p, i, st = (r.get(c) or {} for c in CASES)
        worst = _spectrum_worst(m) if m else math.nan
        to = m.get("takeoff") or {}
        tab.add_row(r["config"], r["airframe"], r["mission"], _f(m.get("completed")),
                    _f(m.get("saturated_pct"), "{:.2f}"), _f(m.get("thrust_std_pct_hover"), "{:.2f}"),
                    _f(worst, "{:.1f}"), _f(m.get("rmse_m")), _f(to.get("overshoot_m")),
                    _f(to.get("rmse_m")), _f(to.get("peak_m")), _f(p.get("rmse_m")),
                    _f(r.get("rmse_over_pid"), "{:.2f}"), _f(i.get("rmse_m")),
                    _f(r.get("impaired_over_main"), "{:.2f}"), _f(st.get("khat_max"), "{:.2f}"),
                    _f(st.get("khat_bound"), "{:.2f}"), _f(st.get("step_settled")))
    Console(width=240).print(tab)


def _spectrum_worst(m: dict) -> float:
    """Largest counted spectrum excess of a flight [dB] (-inf: no bin above the floor)."""
    if m.get("spectrum_peak_db") is not None:
        return m["spectrum_peak_db"]
    vals = [(m.get(k) or {}).get("excess_db") for k in ("spectrum_thrust", "spectrum_tilt")]
    vals = [v for v in vals if v is not None and math.isfinite(v)]
    return max(vals) if vals else (-math.inf if m.get("spectrum_ok") else math.nan)


def markdown_table(rows: list[dict]) -> str:
    """The same figures as :func:`print_table`, as a Markdown table (for the README)."""
    head = ["config", "airframe", "mission", "done", "sat %", "thrust std % hover", "spectrum",
            "RMSE m", "take-off overshoot / RMSE / peak m", "pid RMSE m", "/pid", "20 ms+2 % RMSE m",
            "/clean", "1 m step: khat max / bound, settled", "targets missed"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        m, p, i, st = (r.get(c) or {} for c in CASES)
        to = m.get("takeoff") or {}
        spec = "-" if not m else ("ok" if m.get("spectrum_ok") else f"peak {_f(_spectrum_worst(m), '{:.0f}')} dB")
        miss = [k for k, v in (r.get("targets") or {}).items() if v is False]
        stp = "-" if not st else (f"{_f(st.get('khat_max'), '{:.2f}')} / {_f(st.get('khat_bound'), '{:.2f}')}, "
                                  f"{_f(st.get('step_settled'))}"
                                  if st.get("completed") else f"failed ({st.get('error')})")
        lines.append("| " + " | ".join([
            r["config"], r["airframe"], r["mission"], _f(m.get("completed")),
            _f(m.get("saturated_pct"), "{:.1f}"), _f(m.get("thrust_std_pct_hover"), "{:.1f}"), spec,
            _f(m.get("rmse_m"), "{:.4f}"),
            " / ".join(_f(to.get(k), "{:.3f}") for k in ("overshoot_m", "rmse_m", "peak_m")),
            _f(p.get("rmse_m")), _f(r.get("rmse_over_pid"), "{:.2f}"),
            _f(i.get("rmse_m"), "{:.4f}") if not i or i.get("completed") else f"aborted ({i.get('error')})",
            _f(r.get("impaired_over_main"), "{:.1f}"), stp, ", ".join(miss) or "none"]) + " |")
    return "\n".join(lines) + "\n"


def _jsonable(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return str(o)


def _clean(o):
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, list):
        return [_clean(v) for v in o]
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o


def _load_flights(path: Path) -> list[dict]:
    """Flights of an earlier run: its ``.partial.jsonl`` or its JSON output."""
    text = path.read_text()
    if path.suffix == ".json":
        return [row[c] for row in json.loads(text)["rows"] for c in CASES if row.get(c)]
    return [json.loads(ln) for ln in text.splitlines() if ln.strip()]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--airframes", default="all", help=f"comma-separated of {', '.join(FAMILY)}, or all")
    p.add_argument("--missions", default=",".join(DEFAULT_MISSIONS),
                   help=f"comma-separated of {', '.join(SHIPPED_MISSIONS)} (default: paper_helix)")
    p.add_argument("--cases", default=",".join(CASES),
                   help=f"comma-separated of {', '.join(CASES)} (none: only tabulate --merge files)")
    p.add_argument("--config", default=",".join(CONFIGS), help="before, after or both (default)")
    p.add_argument("--speed", type=float, default=1.0, help="plant speed-up (default 1: real time)")
    p.add_argument("--in-process", action="store_true", help="fly in-process (no sockets, fast)")
    p.add_argument("--jobs", type=int, default=2, help="flights at once (default 2, at most 2)")
    p.add_argument("--port-base", type=int, default=None, metavar="PORT",
                   help="use UDP ports from PORT (80 of them) instead of any free ones")
    p.add_argument("--out", default="bench_robust.json", help="JSON output (default bench_robust.json)")
    p.add_argument("--markdown", default=None, metavar="FILE", help="also write the table as Markdown")
    p.add_argument("--logs", default=None, metavar="DIR",
                   help="flight logs of the MAVLink flights (default: OUT without .json + '.logs')")
    p.add_argument("--merge", action="append", default=[], metavar="FILE",
                   help="add the flights of an earlier run (its .partial.jsonl or JSON output) to the "
                        "table (repeatable)")
    args = p.parse_args(argv)

    args.airframes = list(FAMILY) if args.airframes == "all" else args.airframes.split(",")
    args.missions = args.missions.split(",")
    args.cases = [] if args.cases == "none" else args.cases.split(",")
    args.configs = args.config.split(",")
    for what, vals, known in (("airframe", args.airframes, FAMILY), ("mission", args.missions, SHIPPED_MISSIONS),
                              ("case", args.cases, CASES), ("config", args.configs, CONFIGS)):
        bad = [v for v in vals if v not in known]
        if bad:
            p.error(f"unknown {what}(s) {', '.join(bad)} (known: {', '.join(known)})")
    args.logs = str(Path(args.logs) if args.logs else Path(args.out).with_suffix(".logs"))
    jobs = build_jobs(args)
    if args.port_base is not None:  # each flight its own 40-port window: no race between workers
        for k, j in enumerate(jobs):
            j["port_base"] = args.port_base + 40 * (k % max(1, min(2, args.jobs)))
    jobs_n = max(1, min(2, args.jobs))
    print(f"bench_robust: {len(jobs)} flights, {jobs_n} at a time, "
          f"{'in-process' if args.in_process else f'MAVLink x{args.speed:g}'}", file=sys.stderr)
    load_start = os.getloadavg()[0]
    results = []
    partial = Path(args.out).with_suffix(".partial.jsonl")
    partial.write_text("")  # one line per finished flight, so an interrupted run keeps its flights
    with cf.ProcessPoolExecutor(max_workers=jobs_n) as pool:
        futs = {pool.submit(fly_job, j): j for j in jobs}
        for fut in cf.as_completed(futs):
            j = futs[fut]
            try:
                r = fut.result()
            except Exception as exc:  # one broken flight must not lose the others
                r = {"mission": j["mission"], "airframe": j["airframe"]["name"], "case": j["case"],
                     "config": j["config"], "completed": False, "error": f"{type(exc).__name__}: {exc}",
                     "rmse_m": math.nan}
            results.append(r)
            with partial.open("a") as fh:
                fh.write(json.dumps(_clean(r), default=_jsonable) + "\n")
            print(f"  {r['config']:>7} {r['airframe']:<12} {r['mission']:<12} {r['case']:<9} "
                  f"done={r.get('completed')} rmse={_f(r.get('rmse_m'), '{:.4f}')}", file=sys.stderr)
    merged = []
    for path in args.merge:  # earlier flights first: this run's replace them where they overlap
        merged += _load_flights(Path(path))
    rows = summarise(merged + results)
    order = list(FAMILY)
    rows.sort(key=lambda r: (order.index(r["airframe"]) if r["airframe"] in order else len(order),
                             r["mission"], CONFIGS.index(r["config"]) if r["config"] in CONFIGS else 9))
    print_table(rows)
    if args.markdown:
        Path(args.markdown).write_text(markdown_table(rows))
    doc = {"speed": args.speed, "in_process": args.in_process, "jobs": jobs_n,
           "load_1min_start": load_start, "load_1min_end": os.getloadavg()[0],
           "airframes": {a: {**dataclasses.asdict(FAMILY[a]), "vehicle": vehicle_section(FAMILY[a])}
                         for a in args.airframes},
           "logs": args.logs,
           "criteria": {"spectrum_min_hz": SPECTRUM_MIN_HZ, "spectrum_peak_db": SPECTRUM_PEAK_DB,
                        "spectrum_neighbourhood_hz": SPECTRUM_NEIGHBOURHOOD_HZ,
                        "thrust_peak_floor_pct_hover": THRUST_PEAK_FLOOR_PCT_HOVER,
                        "tilt_peak_floor_deg": TILT_PEAK_FLOOR_DEG, "step_m": STEP_M,
                        "settle_band_m": SETTLE_BAND_M, "step_hold_max_s": STEP_HOLD_S,
                        "sat_max_pct": SAT_MAX_PCT, "thrust_std_max_pct_hover": THRUST_STD_MAX_PCT_HOVER,
                        "rmse_tight_m": RMSE_TIGHT_M, "rmse_worst_m": RMSE_WORST_M,
                        "rmse_over_pid_max": RMSE_OVER_PID_MAX,
                        "takeoff_overshoot_max_m": TAKEOFF_OVERSHOOT_MAX_M,
                        "impaired_over_main_max": IMPAIRED_OVER_MAIN_MAX},
           "rows": rows}
    Path(args.out).write_text(json.dumps(_clean(doc), indent=1, default=_jsonable) + "\n")
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
