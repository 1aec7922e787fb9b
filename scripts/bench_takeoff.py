"""The first seconds on the airframe family: take-off from the ground and starts off the reference.

Flies the shipped helix in process (``offboard_fxt.flights.mission.fly_in_process``: the plant,
its reporting model and the runtime's lift-off decision, no sockets) per airframe of the family
(x500, sih_quadx, arducopter_quad and the generated members lag80 and tw1.6, each with its own
vehicle section, ``gains: auto``, ``observer: auto``, the case-1 disturbance) and per start:
``ground`` (the mission as shipped) and ``0.5 m`` / ``1 m`` (the mission moved that far sideways
from the arming point, so the loop engages that far from its reference once the vehicle is off the
ground). Per flight it prints:

* ``gnd tilt``: the largest tilt commanded before the true lift-off (plant truth: the true height
  first above 2 cm) [deg], target <= 3;
* ``TO peak`` / ``TO over``: the take-off segment's peak error and overshoot [m], targets <= 0.10;
* ``ceil>0.2s``: ticks at the thrust ceiling later than 0.2 s after the loop engaged, target 0;
* ``obs bound``: whether the observer's estimate or adaptive gain reached its bound in the first
  8 s after the loop engaged (the start-up);
* ``tilt``: the largest commanded tilt in the first 3 s after the loop engaged [deg], target
  <= 15 from a 1 m offset;
* ``settle``: time from the loop engaging until the error stays under 0.10 m for the rest of the
  8 s start-up window [s], target <= 3;
* ``hold std``: roll / pitch command std in the hold segments, each about its own mean, pooled
  (:func:`offboard_fxt.runtime.activity.hold_activity`) [deg], target <= 3 on sih_quadx;
  ``w/o lean``: the same for the command less the lean the plant's disturbance demands
  (:func:`disturbance_lean_rad`; under case 1 that lean alone varies by 0.5-1.3 deg (std) in
  the holds, depending on the force's phase in them: the same on every seed in process, where
  the plant starts at arming, and the time the flight began over MAVLink);
* ``RMSE``: tracking RMSE after take-off [m]; ``truth``: the same for the plant's true position
  (in process; the estimate's error since arming taken out);
* at the end of the flight (the landing): ``td tilt``, the largest tilt from the true touchdown
  (plant truth: the first contact after the vehicle flew) to the end, the larger of the one
  commanded and the vehicle's own [deg], target <= 3 (PX4's own controller on real SIH: 12.9);
  ``td thr``, the largest thrust sent after the true touchdown [x hover] (a loop winding up
  against the ground pushes it up); ``disarm``, time from the true touchdown to the disarm [s]
  (over MAVLink, where the autopilot's own landing runs to its end; PX4's own on real SIH:
  4.7 s; in process the flight stands 2 s at idle after the touchdown decision and does not
  disarm: ``-``).

    python scripts/bench_takeoff.py                       # the whole family, three starts
    python scripts/bench_takeoff.py --airframes sih_quadx --starts ground --json runs/takeoff.json
    python scripts/bench_takeoff.py --airframes sih_quadx_ekf2   # sih_quadx with EKF2's estimate error
    python scripts/bench_takeoff.py --loop tilt_activity_max_deg=3    # a loop option over the vehicle's
    python scripts/bench_takeoff.py --mavlink --airframes sih_quadx --starts ground --seeds 1,2,3

With several ``--seeds`` a summary follows the rows: per airframe and start each figure's mean
and range over the seeds (three seconds of holds and one touchdown are single draws of the
estimate's noise; judge a target on the spread).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

from offboard_fxt.flights.mission import CONTACT_FLOWN_M  # noqa: E402

STARTS = {"ground": 0.0, "0.5m": 0.5, "1m": 1.0}
SETTLE_BAND_M = 0.10
LIFT_TRUE_M = 0.02
FLOWN_M = CONTACT_FLOWN_M
"""True height the vehicle must have reached before a ground contact counts as its touchdown [m]
(the same as the in-process flight's)."""
START_UP_S = 8.0   # the start-up window: the observer's bound and the settling are judged in it


class _Shifted:
    """The mission's trajectory moved ``offset_enu_m`` from the arming point (an offset start
    over MAVLink, where the runtime anchors the mission at the arming position)."""

    def __init__(self, traj, offset_enu_m):
        self._t = traj
        self.duration_s = traj.duration_s
        self._off = np.asarray(offset_enu_m, dtype=float)

    def segment_at(self, t_s):
        return self._t.segment_at(t_s)

    def time_at_rise(self, rise_m):
        return self._t.time_at_rise(rise_m)

    def landing_height_at(self, t_s):
        # the landing height moves with the mission
        return self._t.landing_height_at(t_s)

    def sample(self, t_s):
        import dataclasses

        r = self._t.sample(t_s)
        return dataclasses.replace(r, pos_enu_m=np.asarray(r.pos_enu_m) + self._off)


def touchdown_figures(t_s, height_m, on_ground, tilt_deg, thrust_norm, armed=None) -> dict:
    """Touchdown figures of one flight from per-sample arrays of the plant's truth (and what it
    was sent): ``t_true_touchdown_s`` (the first ground contact after the true height passed
    :data:`FLOWN_M`), and from there to the end the largest ``tilt_deg`` (commanded and true,
    whatever the caller passes) and ``thrust_norm``, and with ``armed`` the time to the disarm.
    NaN where the flight has no touchdown (or no disarm)."""
    t = np.asarray(t_s, dtype=float)
    flown = np.nonzero(np.asarray(height_m, dtype=float) > FLOWN_M)[0]
    down = np.asarray(on_ground, dtype=bool)
    idx = np.nonzero(down & (np.arange(t.size) > flown[0]))[0] if flown.size else np.array([], int)
    out = {"t_true_touchdown_s": math.nan, "touchdown_tilt_deg": math.nan,
           "touchdown_thrust_max": math.nan, "disarmed_after_touchdown_s": math.nan}
    if not idx.size:
        return out
    i = int(idx[0])
    after = np.arange(t.size) >= i
    out["t_true_touchdown_s"] = float(t[i])
    out["touchdown_tilt_deg"] = float(np.nanmax(np.asarray(tilt_deg, dtype=float)[after]))
    out["touchdown_thrust_max"] = float(np.nanmax(np.asarray(thrust_norm, dtype=float)[after]))
    if armed is not None:
        off = np.nonzero(after & ~np.asarray(armed, dtype=bool))[0]
        if off.size:
            out["disarmed_after_touchdown_s"] = float(t[off[0]] - t[i])
    return out


def _truth_touchdown(truth_dir: Path, hover: float) -> dict:
    """:func:`touchdown_figures` of a MAVLink flight from the plant's truth log and the
    attitude setpoints it received (``truth.csv``, ``setpoints.csv``): the tilt is the larger of
    the vehicle's own and the last setpoint's at each truth sample."""
    tr = np.genfromtxt(truth_dir / "truth.csv", delimiter=",", names=True, dtype=None, encoding="utf-8")
    sp = np.genfromtxt(truth_dir / "setpoints.csv", delimiter=",", names=True, dtype=None, encoding="utf-8")
    t = np.asarray(tr["t_s"], dtype=float)
    true_tilt = np.degrees(np.arccos(np.clip(np.cos(tr["roll_rad"]) * np.cos(tr["pitch_rad"]), -1, 1)))
    att = np.asarray(sp["msg"]) == "SET_ATTITUDE_TARGET"
    qx, qy = np.asarray(sp["qx"], dtype=float)[att], np.asarray(sp["qy"], dtype=float)[att]
    qn = (np.asarray(sp["qw"], dtype=float)[att] ** 2 + qx ** 2 + qy ** 2 + np.asarray(sp["qz"], dtype=float)[att] ** 2)
    cmd_tilt = np.degrees(np.arccos(np.clip(1 - 2 * (qx ** 2 + qy ** 2) / qn, -1, 1)))
    t_sp = np.asarray(sp["t_s"], dtype=float)[att]
    j = np.clip(np.searchsorted(t_sp, t, side="right") - 1, 0, max(t_sp.size - 1, 0))
    cmd_at = np.where(t >= (t_sp[0] if t_sp.size else math.inf), cmd_tilt[j] if t_sp.size else 0.0, 0.0)
    armed = np.asarray(tr["armed"], dtype=float) > 0.5
    h = -np.asarray(tr["z_ned_m"], dtype=float)
    h = h - (h[np.argmax(armed)] if armed.any() else h[0])
    return touchdown_figures(t, h, np.asarray(tr["on_ground"], dtype=float) > 0.5, np.maximum(true_tilt, cmd_at),
                             np.asarray(tr["thrust_sp_norm"], dtype=float) / hover, armed)


def _plan(airframe: str, loop: tuple = ()):
    import bench_robust as br
    import yaml

    from offboard_fxt.mission.loader import parse_mission_text
    from offboard_fxt.runtime.plan import plan_from_mission

    af = br.AIRFRAMES[airframe]
    text = br.mission_text("paper_helix", af, "after")
    if loop:
        d = yaml.safe_load(text)
        d.setdefault("loop", {}).update(dict(loop))
        text = yaml.safe_dump(d, sort_keys=False)
    return af, plan_from_mission(parse_mission_text(text, str(ROOT / "missions" / "paper_helix.yaml")))


def _fly_mavlink(af, plan, offset_m: float, speed: float, log_root: Path, disturbance: str = "case1",
                 seed: int = 1) -> dict:
    """One flight over MAVLink against a ``sitl-plant`` subprocess; the same arrays as the
    in-process flight, the true height from the plant's truth log (interpolated on the
    flight log's vehicle times)."""
    import dataclasses

    import bench_robust as br

    from offboard_fxt.runtime.flightlog import read_log

    make = plan.make_trajectory
    plan = dataclasses.replace(plan, make_trajectory=lambda yaw: _Shifted(make(yaw), (offset_m, 0.0, 0.0)))
    out_dir = log_root / f"{af.name}_{offset_m:g}m_{disturbance}" / f"seed{seed}"
    out_dir.mkdir(parents=True, exist_ok=True)
    args = ["--speed", str(speed), "--quiet", "--airframe", af.plant, "--autopilot", af.autopilot,
            "--disturbance", disturbance, "--seed", str(seed), "--log", str(out_dir / "truth")]
    summary, flight = br.fly_over_mavlink(plan, args, out_dir)
    _, c = read_log(out_dir / "log")
    fly = np.isfinite(c["thrust_norm"])
    truth = np.genfromtxt(out_dir / "truth" / "truth.csv", delimiter=",", names=True, dtype=None,
                          encoding="utf-8")
    t_tr = np.asarray(truth["t_s"], dtype=float)
    h_tr = -np.asarray(truth["z_ned_m"], dtype=float)
    armed = np.nonzero(np.asarray(truth["armed"], dtype=float) > 0.5)[0]
    h0 = h_tr[armed[0]] if armed.size else h_tr[0]
    t = c["t_s"][fly]
    g = summary.get("ground") or {}
    t0 = flight.t_track0
    return {
        "t_s": t, "true_height_m": np.interp(t, t_tr, h_tr) - h0,
        "tilt_cmd_rad": np.arccos(np.clip(np.cos(c["roll_cmd_rad"][fly]) * np.cos(c["pitch_cmd_rad"][fly]), -1, 1)),
        "err_m": np.sqrt(c["ex_m"][fly] ** 2 + c["ey_m"][fly] ** 2 + c["ez_m"][fly] ** 2),
        "thrust_norm": c["thrust_norm"][fly], "segment": np.array([s.split(":", 1)[-1] for s in c["segment"][fly]]),
        "khat": np.column_stack([c[k][fly] for k in ("khat_x", "khat_y", "khat_z")]),
        "dhat": np.column_stack([c[k][fly] for k in ("dhat_x_m_s2", "dhat_y_m_s2", "dhat_z_m_s2")]),
        "roll_cmd_rad": c["roll_cmd_rad"][fly], "pitch_cmd_rad": c["pitch_cmd_rad"][fly],
        "yaw_cmd_rad": c["yaw_cmd_rad"][fly],
        "t_liftoff_s": (t0 + g["liftoff_after_arming_s"]) if g.get("liftoff_after_arming_s") is not None else math.nan,
        "takeoff": summary.get("takeoff", {}), "ok": bool(summary["ok"]), "error": summary["error"],
        "touchdown": _truth_touchdown(out_dir / "truth", plan.thrust.hover_thrust),
    }


def disturbance_lean_rad(t_s, yaw_rad, disturbance: str, seed: int = 1, g_m_s2: float = 9.81):
    """Roll and pitch [rad] that cancel the plant's disturbance acceleration at vehicle times
    ``t_s`` [s] for the commanded yaw ``yaw_rad`` [rad, ENU] (ZYX Euler angles of the thrust axis
    along ``(0, 0, g) - d``, ``d`` the plant's disturbance acceleration, ENU).

    The lean a disturbance demands is no activity of the loop: under case 1 the sideways force
    turns at 1 rad/s, so in a 3 s hold the lean alone varies by 0.5-1.3 deg (std) per axis,
    depending on the force's phase in the hold (in process the same on every seed, the plant
    starting at arming; over MAVLink the time the flight began). What stays beyond it on a
    vehicle whose estimate is the truth (x500: 0.9 deg in process) is the loop's own answer to
    the turning force and the hold's entry. A wind acts through drag, not as an acceleration:
    its lean is not counted here (zero)."""
    from offboard_fxt.frames import ned_to_enu
    from sitl_plant.vehicle import Environment

    t = np.asarray(t_s, dtype=float)
    yaw = np.asarray(yaw_rad, dtype=float)
    env = Environment(disturbance, seed)
    row = np.zeros(9)
    d_enu = np.empty((t.size, 3))
    for i, ti in enumerate(t):
        env.row_into(float(ti), row)
        d_enu[i] = ned_to_enu(row[:3])  # the plant's rows are NED
    ax, ay, az = -d_enu[:, 0], -d_enu[:, 1], g_m_s2 - d_enu[:, 2]
    n = np.sqrt(ax * ax + ay * ay + az * az)
    nx, ny, nz = ax / n, ay / n, az / n
    sp, cp = np.sin(yaw), np.cos(yaw)
    roll = np.arcsin(np.clip(nx * sp - ny * cp, -1.0, 1.0))
    pitch = np.arctan2(nx * cp + ny * sp, nz)
    return roll, pitch


def fly(airframe: str, start: str, mavlink: bool = False, speed: float = 1.0,
        log_root: str | None = None, disturbance: str = "case1", loop: tuple = (), seed: int = 1) -> dict:
    """One flight (in process, or over MAVLink against sitl-plant) and its first-seconds
    figures."""
    from offboard_fxt.flights.mission import fly_in_process
    from offboard_fxt.runtime.activity import hold_activity

    af, plan = _plan(airframe, loop)
    obs = plan.make_step().controller.observer.params
    w0 = time.process_time()
    if mavlink:
        r = _fly_mavlink(af, plan, STARTS[start], speed, Path(log_root or "runs/bench_takeoff"), disturbance, seed)
    else:
        r = fly_in_process(plan, airframe=af.plant, disturbance=disturbance, seed=seed,
                           reference_offset_enu_m=(STARTS[start], 0.0, 0.0))
        r["ok"], r["error"] = True, None
        # the logged ticks end at the touchdown decision (the ticks levelled on a suspected
        # contact are not logged), so the flight follows the true contact itself: from there the
        # tilt (the setpoint in force, the one sent from the air included, and the vehicle's
        # own) and the thrust in force, as the truth log counts them over MAVLink; in process
        # the flight stands 2 s level at the touchdown thrust and does not disarm
        r["touchdown"] = {"t_true_touchdown_s": r["t_true_touchdown_s"],
                          "touchdown_tilt_deg": r["tilt_from_contact_deg"],
                          "touchdown_thrust_max": r["thrust_from_contact_norm"] / plan.thrust.hover_thrust,
                          "disarmed_after_touchdown_s": math.nan}
    cpu = time.process_time() - w0
    t = r["t_s"] - r["t_s"][0]
    h = r["true_height_m"]
    tilt = np.degrees(r["tilt_cmd_rad"])
    up = np.nonzero(h > LIFT_TRUE_M)[0]
    i_true = int(up[0]) if up.size else t.size
    t_eng = r["t_liftoff_s"] - r["t_s"][0] if math.isfinite(r["t_liftoff_s"]) else 0.0
    after = t >= t_eng
    e = r["err_m"]
    late = after & (t > t_eng + 0.2)
    thr_max = plan.thrust.thr_max
    ceiling = int(np.sum(late & (r["thrust_norm"] >= thr_max - 1e-9)))
    seg = r["segment"]
    to_end = np.nonzero(seg == "takeoff")[0]
    post = np.zeros(t.size, bool)
    post[(to_end[-1] + 1 if to_end.size else 0):] = True
    kmax = obs.k_max if obs.k_max is not None else math.inf
    dmax = obs.dhat_max_m_s2 if obs.dhat_max_m_s2 is not None else math.inf
    start_up = after & (t <= t_eng + START_UP_S)
    bound = bool(np.any(start_up & (np.max(r["khat"], axis=1) >= kmax - 1e-9))
                 or np.any(start_up & (np.max(np.abs(r["dhat"]), axis=1) >= dmax - 1e-9)))
    out_band = np.nonzero(start_up & (e > SETTLE_BAND_M))[0]
    settle = float(t[out_band[-1]] - t_eng) if out_band.size else 0.0
    first3 = after & (t <= t_eng + 3.0)
    act = hold_activity(t, seg, r["roll_cmd_rad"], r["pitch_cmd_rad"])
    lean_roll, lean_pitch = disturbance_lean_rad(r["t_s"], r["yaw_cmd_rad"], disturbance, seed,
                                                 plan.thrust.g_m_s2)
    act_free = hold_activity(t, seg, r["roll_cmd_rad"] - lean_roll, r["pitch_cmd_rad"] - lean_pitch)
    return {
        "airframe": airframe, "start": start, "seed": seed, "path": "mavlink" if mavlink else "in-process",
        "completed": r["ok"], "error": r["error"], "cpu_s": cpu,
        "t_true_lift_s": float(t[i_true]) if i_true < t.size else math.nan,
        "t_liftoff_decision_s": t_eng,
        "height_at_decision_m": float(h[np.searchsorted(t, t_eng)] - h[0]) if t_eng > 0.0 else math.nan,
        "ground_tilt_deg": float(tilt[:i_true].max()) if i_true > 0 else 0.0,
        "takeoff_peak_m": r["takeoff"].get("peak_m", math.nan),
        "takeoff_overshoot_m": r["takeoff"].get("overshoot_m", math.nan),
        "ceiling_ticks_after_0_2s": ceiling,
        "observer_at_bound": bound,
        "tilt_first_3s_deg": float(tilt[first3].max()) if first3.any() else math.nan,
        "settle_s": settle,
        "hold_roll_std_deg": act.roll_std_deg,
        "hold_pitch_std_deg": act.pitch_std_deg,
        "hold_roll_std_beyond_lean_deg": act_free.roll_std_deg,
        "hold_pitch_std_beyond_lean_deg": act_free.pitch_std_deg,
        "rmse_after_takeoff_m": float(np.sqrt(np.mean(e[post] ** 2))) if post.any() else math.nan,
        "rmse_truth_after_takeoff_m": (float(np.sqrt(np.mean(np.sum(r["true_err_enu_m"][post] ** 2, axis=1))))
                                       if post.any() and "true_err_enu_m" in r else math.nan),
        **{k: v for k, v in r["touchdown"].items() if k != "t_true_touchdown_s"},
    }


def _row(m: dict) -> str:
    return (f"{m['airframe']:<16}{m['start']:<7}{m['seed']:>4} {m['ground_tilt_deg']:>9.1f}{m['takeoff_peak_m']:>9.3f}"
            f"{m['takeoff_overshoot_m']:>9.3f}{m['ceiling_ticks_after_0_2s']:>10d}"
            f"{'yes' if m['observer_at_bound'] else 'no':>10}{m['tilt_first_3s_deg']:>7.1f}"
            f"{m['settle_s']:>8.2f}{m['hold_roll_std_deg']:>7.2f}/{m['hold_pitch_std_deg']:<5.2f}"
            f"{m['hold_roll_std_beyond_lean_deg']:>7.2f}/{m['hold_pitch_std_beyond_lean_deg']:<5.2f}"
            f"{m['rmse_after_takeoff_m']:>8.4f}{m['rmse_truth_after_takeoff_m']:>8.4f}"
            f"{m['touchdown_tilt_deg']:>8.1f}{m['touchdown_thrust_max']:>7.2f}"
            + (f"{m['disarmed_after_touchdown_s']:>8.2f}" if math.isfinite(m["disarmed_after_touchdown_s"]) else f"{'-':>8}")
            + ("" if m["completed"] else f"  FAILED: {m['error']}"))


SUMMARY_FIELDS = (("ground_tilt_deg", "gnd tilt", "{:.1f}"), ("takeoff_peak_m", "TO peak", "{:.3f}"),
                  ("tilt_first_3s_deg", "tilt", "{:.1f}"), ("settle_s", "settle", "{:.2f}"),
                  ("hold_roll_std_deg", "hold roll", "{:.2f}"),
                  ("hold_roll_std_beyond_lean_deg", "w/o lean", "{:.2f}"), ("rmse_after_takeoff_m", "RMSE", "{:.4f}"),
                  ("touchdown_tilt_deg", "td tilt", "{:.1f}"))
"""Figures :func:`_seed_summary` spreads over the seeds (key, label, format)."""


def _seed_summary(results: list[dict]) -> str:
    """Per airframe and start, each figure of :data:`SUMMARY_FIELDS` over the seeds flown:
    ``mean (min-max)``; a figure with no finite value (no contact) reads ``-``. A 3 s hold or a
    single touchdown is one draw of the estimate's noise, so a target is judged on the spread."""
    groups: dict[tuple, list[dict]] = {}
    for m in results:
        groups.setdefault((m["airframe"], m["start"]), []).append(m)
    lines = ["over the seeds: mean (min-max)"]
    for (af, start), rows in groups.items():
        parts = []
        for key, label, fmt in SUMMARY_FIELDS:
            v = np.array([r[key] for r in rows], dtype=float)
            v = v[np.isfinite(v)]
            parts.append(f"{label} " + (f"{fmt.format(v.mean())} ({fmt.format(v.min())}-{fmt.format(v.max())})"
                                        if v.size else "-"))
        lines.append(f"{af:<16}{start:<7}n={len(rows)}  " + ", ".join(parts))
    return "\n".join(lines)


def main(argv=None) -> int:
    import bench_robust as br

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--airframes", default=",".join(br.FAMILY), help="comma list (default: the family)")
    ap.add_argument("--starts", default=",".join(STARTS), help="comma list of ground, 0.5m, 1m")
    ap.add_argument("--jobs", type=int, default=2, help="flights at a time (processes)")
    ap.add_argument("--json", type=Path, help="write every flight's figures here")
    ap.add_argument("--mavlink", action="store_true",
                    help="fly over MAVLink against a sitl-plant subprocess (real time / --speed)")
    ap.add_argument("--speed", type=float, default=1.0, help="plant speed-up with --mavlink")
    ap.add_argument("--logs", default="runs/bench_takeoff", help="flight and truth logs of --mavlink")
    ap.add_argument("--disturbance", default="case1", choices=("none", "case1", "case2"),
                    help="the plant's disturbance (case 1: 0.5 m/s^2 sideways, a step when the "
                         "ground lets the vehicle go)")
    ap.add_argument("--seeds", default="1",
                    help="comma list of the plant's seeds (its estimate noise and disturbance draws); "
                         "one row per seed")
    ap.add_argument("--loop", action="append", default=[], metavar="KEY=VALUE",
                    help="a loop option over the vehicle's (YAML value), e.g. tilt_activity_max_deg=3")
    args = ap.parse_args(argv)
    import yaml

    loop = []
    for item in args.loop:
        key, sep, val = item.partition("=")
        if not sep or not key:
            ap.error(f"--loop: expected KEY=VALUE, got {item!r}")
        loop.append((key, yaml.safe_load(val)))
    loop = tuple(loop)
    afs = [a for a in args.airframes.split(",") if a]
    starts = [s for s in args.starts.split(",") if s]
    for a in afs:
        if a not in br.AIRFRAMES:
            ap.error(f"--airframes: unknown airframe {a!r} (known: {', '.join(br.AIRFRAMES)})")
    for s in starts:
        if s not in STARTS:
            ap.error(f"--starts: unknown start {s!r} (known: {', '.join(STARTS)})")
    try:
        seeds = [int(x) for x in args.seeds.split(",") if x]
    except ValueError:
        ap.error(f"--seeds: expected a comma list of integers, got {args.seeds!r}")
    if not seeds:
        ap.error("--seeds: no seed given")
    jobs = [(a, s, k) for a in afs for s in starts for k in seeds]
    print(f"disturbance: {args.disturbance}" + (f", loop: {dict(loop)}" if loop else ""))
    print(f"{'airframe':<16}{'start':<7}{'seed':>4} {'gnd tilt':>9}{'TO peak':>9}{'TO over':>9}{'ceil>0.2s':>10}"
          f"{'obs bound':>10}{'tilt':>7}{'settle':>8}{'hold std':>13}{'w/o lean':>13}{'RMSE':>8}{'truth':>8}"
          f"{'td tilt':>8}{'td thr':>7}{'disarm':>8}")
    results = []
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        n = len(jobs)
        a_, s_, k_ = zip(*jobs, strict=True)
        for m in pool.map(fly, a_, s_, [args.mavlink] * n, [args.speed] * n,
                          [args.logs] * n, [args.disturbance] * n, [loop] * n, k_):
            results.append(m)
            print(_row(m), flush=True)
    if len(seeds) > 1:
        print(_seed_summary(results))
    print("targets: gnd tilt <= 3 deg, TO peak and overshoot <= 0.10 m, 0 ceiling ticks after 0.2 s, "
          "tilt <= 15 deg from a 1 m offset, settle <= 3 s, hold roll std <= 3 deg on sih_quadx, "
          "td tilt <= 3 deg and a disarm after touchdown (PX4's own on real SIH: 12.9 deg, 4.7 s)")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
