"""Steady flight, gently: the hold activity a loop configuration costs, against its tracking.

Two tables, each row a loop configuration, measured the same way:

* ``paper``  the paper's model (``offboard_fxt.sim.run_closed_loop``, its ideal attitude loop:
             63 % rise of a 5 deg tilt step in 54 ms) flown with white noise on the state the
             controller sees (default 0.01 m and 0.02 m/s per 30 Hz tick), with the gain rule
             for the shipped x500 vehicle file and that noise: the commanded tilt's std in a
             30 s hold and the RMSE against the truth in the hold and on the paper's spiral
             (after 5 s).
* ``plant``  the bundled plant in process (the robustness bench's ``--in-process`` harness, the
             airframe's reporting model: on sih_quadx_ekf2 EKF2's fitted estimate error, on
             sih_quadx and the generated SIH-like members its white-noise one; the flight ends
             at touchdown) per airframe (sih_quadx_ekf2 and the family): roll / pitch command std in the holds of a hold mission
             (take-off to 2 m, 15 s hold, 2 m goto, 15 s hold, land; calm air;
             :func:`offboard_fxt.runtime.activity.hold_activity`) and the RMSE after take-off
             of the shipped helix with the case-1 disturbance (the robustness bench's ``main``
             case), means over ``--seeds``; each RMSE also against the plant's true position
             (the reference flown; the estimate's wander since arming included) and both above
             0.2 Hz (what the gains change; the wander lies below).

Configurations: ``lag-only`` (``gains: auto`` without an activity budget, the default: alpha
0.55, fused velocity, feed-forward lead), single changes to it (``raw``, ``filtered``, ``fused
1 s``, ``no lead``), ``rule`` (``loop.tilt_activity_max_deg: 3``: the pole and velocity path from
the vehicle's noise, :func:`offboard_fxt.control.tuning.flight_gains`) and single changes to
that. ``--grid`` flies instead every combination of velocity path (raw, filtered, fused),
feed-forward lead (on, off), prediction (on, off) and pole factor (:data:`GRID_ALPHAS`) with
the lag-only gains at that pole (``--only`` picks rows by name).

Usage::

    python scripts/bench_hold.py --markdown runs/bench_hold.md --out runs/bench_hold.json
    python scripts/bench_hold.py --tables plant --airframes sih_quadx_ekf2 --seeds 1
    python scripts/bench_hold.py --tables plant --grid --airframes sih_quadx_ekf2 --seeds 1,2,3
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

PLANT_AIRFRAMES = ("sih_quadx_ekf2", "sih_quadx", "lag80", "tw1.6", "x500", "arducopter_quad")
SIH_LIKE = ("sih_quadx_ekf2", "sih_quadx", "lag80", "tw1.6")
TARGET_HOLD_STD_DEG = 3.0
"""The hold activity target on the SIH-like members [deg] (PX4's own controller: 3.1)."""

HOLD_MISSION = {
    "name": "holds",
    "description": "take-off to 2 m, 15 s hold, 2 m goto, 15 s hold, land",
    "frame": {"convention": "enu", "yaw": "keep"},
    "safety": {"geofence": {"type": "cylinder", "centre_m": [0.0, 0.0], "radius_m": 5.0,
                            "min_z_m": -0.5, "max_z_m": 6.0},
               "max_tilt_deg": 35.0, "max_speed_m_s": 2.0, "max_position_error_m": 1.5,
               "telemetry_timeout_s": 0.5, "fault_action": "land"},
    "segments": [{"type": "takeoff", "height_m": 2.0, "speed_m_s": 0.5},
                 {"type": "hold", "duration_s": 15.0},
                 {"type": "goto", "point_m": [2.0, 0.0, 2.0], "duration_s": 4.0},
                 {"type": "hold", "duration_s": 15.0},
                 {"type": "land", "speed_m_s": 0.5}],
}
HELIX = ROOT / "offboard_fxt" / "examples" / "missions" / "paper_helix.yaml"
LOOP_BASE = {"thrust_lag": True, "predict": True, "takeoff_gate": True, "velocity": "fused",
             "feedforward_lead": True, "tilt_decouple": True}


@dataclasses.dataclass(frozen=True)
class Config:
    """One row: how the gains are placed and what the loop changes."""

    name: str
    rule: bool                       # gains from the noise-aware rule (else the lag-only one)
    loop: tuple = ()                 # (key, value) overrides of the loop section
    velocity_from_rule: bool = True  # the rule's velocity path (with ``rule``)
    alpha: float | None = None       # pole factor of the lag-only rule (None: its ALPHA)


CONFIGS = (
    Config("lag-only", False),
    Config("lag-only, raw", False, (("velocity", "raw"),)),
    Config("lag-only, filtered", False, (("velocity", "filtered"),)),
    Config("lag-only, fused 1 s", False, (("velocity_fuse_tau_s", 1.0),)),
    Config("lag-only, no lead", False, (("feedforward_lead", False),)),
    Config("rule", True),
    Config("rule, raw", True, (("velocity", "raw"),), velocity_from_rule=False),
    Config("rule, fused", True, (("velocity", "fused"),), velocity_from_rule=False),
    Config("rule, no lead", True, (("feedforward_lead", False),)),
)


# ------------------------------------------------------------------------------------ vehicles
def vehicle_of(name: str) -> tuple[str, dict]:
    """(plant airframe, mission vehicle section) of a family member, as the robustness bench."""
    from scripts.bench_robust import AIRFRAMES, vehicle_section

    af = AIRFRAMES[name]
    return af.plant, vehicle_section(af)


def _gains(vehicle, rule: bool, alpha: float | None = None):
    from offboard_fxt.control.tuning import ALPHA, DEFAULT_ATTITUDE_TAU_S, flight_gains

    att = vehicle.attitude_tau_s if vehicle.attitude_tau_s is not None else DEFAULT_ATTITUDE_TAU_S
    return flight_gains(vehicle.thrust_lag_s, att, velocity_noise_m_s=vehicle.velocity_noise_m_s or 0.0,
                        position_noise_m=vehicle.position_noise_m or 0.0, g_m_s2=vehicle.g_m_s2,
                        alpha=ALPHA if alpha is None else alpha,
                        tilt_activity_max_deg=TARGET_HOLD_STD_DEG if rule else None)


def mission_yaml(base: dict, vehicle: dict, cfg: Config, source: str) -> tuple[str, dict]:
    """The mission flown for a configuration, and what the rule placed (alpha, velocity)."""
    from offboard_fxt.mission.loader import parse_mission_text

    d = dict(base)
    d["vehicle"] = vehicle
    d["loop"] = dict(LOOP_BASE)
    d["controller"], d["observer"] = {"name": "fxt", "gains": "auto"}, "auto"
    v = parse_mission_text(yaml.safe_dump(d, sort_keys=False), source).vehicle
    fg = _gains(v, cfg.rule, cfg.alpha)
    d["controller"] = {"name": "fxt", "gains": dataclasses.asdict(fg.gains)}
    d["observer"] = dataclasses.asdict(fg.observer)
    if cfg.rule and cfg.velocity_from_rule:
        d["loop"]["velocity"] = fg.velocity.velocity
        d["loop"]["velocity_fuse_tau_s"] = fg.velocity.fuse_tau_s
    d["loop"].update(dict(cfg.loop))
    placed = {"alpha": fg.alpha, "velocity": d["loop"]["velocity"],
              "fuse_tau_s": d["loop"].get("velocity_fuse_tau_s", 0.3),
              "activity_pred_deg": fg.activity_deg if cfg.rule else None}
    return yaml.safe_dump(d, sort_keys=False), placed


# ------------------------------------------------------------------------------------ plant
def plant_job(job: dict) -> dict:
    """One in-process flight (worker process), through the robustness bench's in-process harness
    (``tests/control/harness.py``: the plant's reporting model, lift-off from motion, the flight
    ends at touchdown as the runtime's does)."""
    from offboard_fxt.mission.loader import parse_mission_text
    from offboard_fxt.runtime.activity import hold_activity
    from offboard_fxt.runtime.plan import plan_from_mission
    from sitl_plant.airframe import load_airframe
    from tests.control.harness import Impairments, fly

    t0 = time.monotonic()
    plan = plan_from_mission(parse_mission_text(job["yaml"], job["source"]))
    r = fly(plan, load_airframe(job["plant"]), Impairments(), disturbance=job["disturbance"], seed=job["seed"])
    rec = r["rec"]
    act = hold_activity(rec["t"], rec["seg"], rec["roll_cmd"], rec["pitch_cmd"])
    return {"roll_std_deg": act.roll_std_deg, "pitch_std_deg": act.pitch_std_deg,
            "rmse_m": float(r["metrics"].get("rmse_after_takeoff_m", math.nan)),
            "rmse_truth_m": float(r["metrics"].get("rmse_truth_after_takeoff_m", math.nan)),
            "rmse_truth_hp_m": float(r["metrics"].get("rmse_truth_hp_after_takeoff_m", math.nan)),
            "rmse_hp_m": float(r["metrics"].get("rmse_hp_after_takeoff_m", math.nan)),
            "saturated_ticks": int(np.sum(rec["sat"])), "ended": r["ended"],
            "wall_s": time.monotonic() - t0}


GRID_ALPHAS = (0.55, 0.45, 0.35)
GRID_VELOCITY = ("raw", "filtered", "fused")


def grid_configs() -> tuple[Config, ...]:
    """The ``--grid`` rows: velocity path x feed-forward lead x prediction x pole factor, gains
    from the lag-only rule at that pole factor (``velocity: auto`` is ``fused`` or ``raw`` by the
    vehicle's noise: the same rows)."""
    out = []
    for a in GRID_ALPHAS:
        for vel in GRID_VELOCITY:
            for lead in (True, False):
                for pred in (True, False):
                    name = f"a{a:g} {vel}{'' if lead else ' nolead'}{'' if pred else ' nopred'}"
                    out.append(Config(name, False, (("velocity", vel), ("feedforward_lead", lead),
                                                    ("predict", pred)), alpha=a))
    return tuple(out)


FEW_CONFIGS = ("lag-only", "lag-only, raw", "lag-only, no lead", "rule", "rule, raw")
"""The rows flown on the other SIH-like members (``--all-configs``: every row everywhere)."""
RULE_ONLY = ("lag-only", "rule")
"""The rows flown on the airframes outside the SIH-like ones (the rule's effect there)."""


def configs_for(name: str, every: bool) -> tuple[Config, ...]:
    if every or name == "sih_quadx_ekf2":
        return CONFIGS
    keep = FEW_CONFIGS if name in SIH_LIKE else RULE_ONLY
    return tuple(c for c in CONFIGS if c.name in keep)


def plant_table(airframes, seeds, jobs: int, every: bool = False, configs=None) -> list[dict]:
    """The configurations on each airframe: hold activity (hold mission, calm) and RMSE (helix,
    case 1), means over the seeds (``configs``: these rows on every airframe)."""
    helix = yaml.safe_load(HELIX.read_text())
    work = []
    rows = []
    for name in airframes:
        plant, veh = vehicle_of(name)
        for cfg in configs_for(name, every) if configs is None else configs:
            hy, placed = mission_yaml(HOLD_MISSION, veh, cfg, str(ROOT / "missions" / "holds.yaml"))
            xy, _ = mission_yaml(helix, veh, cfg, str(HELIX))
            row = {"airframe": name, "config": cfg.name, **placed, "hold": [], "helix": []}
            rows.append(row)
            for s in seeds:
                work.append((row, "hold", {"yaml": hy, "source": str(ROOT / "missions" / "holds.yaml"),
                                           "plant": plant, "seed": s, "disturbance": "none"}))
                work.append((row, "helix", {"yaml": xy, "source": str(HELIX), "plant": plant, "seed": s,
                                            "disturbance": "case1"}))
    with cf.ProcessPoolExecutor(max_workers=jobs) as ex:
        futs = {ex.submit(plant_job, j): (row, kind) for row, kind, j in work}
        for f in cf.as_completed(futs):
            row, kind = futs[f]
            row[kind].append(f.result())
    for row in rows:
        h, x = row.pop("hold"), row.pop("helix")
        row["roll_std_deg"] = float(np.mean([r["roll_std_deg"] for r in h]))
        row["pitch_std_deg"] = float(np.mean([r["pitch_std_deg"] for r in h]))
        row["rmse_hold_mission_m"] = float(np.mean([r["rmse_m"] for r in h]))
        row["rmse_m"] = float(np.mean([r["rmse_m"] for r in x]))
        row["rmse_truth_m"] = float(np.mean([r["rmse_truth_m"] for r in x]))
        row["rmse_truth_hold_mission_m"] = float(np.mean([r["rmse_truth_m"] for r in h]))
        for key in ("rmse_truth_hp_m", "rmse_hp_m"):
            row[key] = float(np.mean([r[key] for r in x]))
            row[key[:-2] + "_hold_mission_m"] = float(np.mean([r[key] for r in h]))
        row["rmse_seeds_m"] = [r["rmse_m"] for r in x]
        row["saturated_ticks"] = int(sum(r["saturated_ticks"] for r in h + x))
    return rows


# ------------------------------------------------------------------------------------ paper model
def paper_row(cfg: Config, noise: tuple[float, float], seed: int, rate_hz: float) -> dict:
    """One configuration on the paper's model with state noise (``noise``: m, m/s)."""
    from offboard_fxt.control.config import LoopOptions
    from offboard_fxt.control.factory import make_position_controller
    from offboard_fxt.control.tuning import flight_gains
    from offboard_fxt.mission.vehicles import bundled_vehicle, read_vehicle_file
    from offboard_fxt.model import PAPER_QUAD
    from offboard_fxt.sim.closed_loop import StateNoise, run_closed_loop
    from offboard_fxt.sim.scenario import PAPER_REFERENCE
    from offboard_fxt.types import Reference

    # the shipped missions' vehicle (x500 file) flown on the paper's body: the white noise's
    # 1 s fit figures are the noise itself to within 4 %
    x500 = read_vehicle_file(bundled_vehicle("x500"))
    fg = flight_gains(x500["thrust_lag_s"], x500["attitude_tau_s"], velocity_noise_m_s=noise[1],
                      position_noise_m=noise[0], tilt_activity_max_deg=TARGET_HOLD_STD_DEG if cfg.rule else None)
    loop = {"predict": True, "attitude_tau_s": x500["attitude_tau_s"], "velocity": "fused",
            "feedforward_lead": True, "tilt_decouple": True}
    if cfg.rule and cfg.velocity_from_rule:
        loop.update(velocity=fg.velocity.velocity, velocity_fuse_tau_s=fg.velocity.fuse_tau_s)
    loop.update(dict(cfg.loop))
    mg = PAPER_QUAD.mass_kg * PAPER_QUAD.g_m_s2
    limits = {"max_tilt_rad": math.radians(x500["max_tilt_deg"]),
              "max_total_tilt_rad": math.radians(x500["max_tilt_deg"]),
              "thrust_min_n": 0.12 * mg / 0.5, "thrust_max_n": 2.0 * mg}
    out = {"config": cfg.name, "alpha": fg.alpha, "velocity": loop["velocity"]}

    def make():
        return make_position_controller("fxt", mass_kg=PAPER_QUAD.mass_kg, g_m_s2=PAPER_QUAD.g_m_s2,
                                        gains=fg.gains, observer=fg.observer, limits=limits,
                                        loop=LoopOptions(**loop))

    sn = StateNoise(noise[0], noise[1], seed)
    hold = run_closed_loop(make(), lambda t: Reference(t_s=t, pos_enu_m=(0.0, 0.0, 1.0)), 35.0,
                           control_rate_hz=rate_hz, initial_pos_enu_m=(0.0, 0.0, 1.0),
                           initial_euler_rad=(0.0, 0.0, 0.0), state_noise=sn, record_every=10)
    m = hold.t >= 5.0
    tilt = np.arccos(np.clip(np.cos(hold.att_cmd[m, 0]) * np.cos(hold.att_cmd[m, 1]), -1.0, 1.0))
    out["tilt_std_deg"] = math.degrees(float(np.std(tilt)))
    out["roll_std_deg"] = math.degrees(float(np.std(hold.att_cmd[m, 0])))
    out["rmse_hold_m"] = float(np.sqrt(np.mean(np.sum(hold.err_pos[m] ** 2, axis=1))))
    spiral = run_closed_loop(make(), PAPER_REFERENCE, 30.0, control_rate_hz=rate_hz, state_noise=sn,
                             record_every=10)
    k = spiral.t >= 5.0
    out["rmse_spiral_m"] = float(np.sqrt(np.mean(np.sum(spiral.err_pos[k] ** 2, axis=1))))
    out["diverged"] = bool(hold.meta["diverged"] or spiral.meta["diverged"])
    return out


def paper_table(noise, seeds, rate_hz: float, jobs: int) -> list[dict]:
    rows = []
    with cf.ProcessPoolExecutor(max_workers=jobs) as ex:
        futs = {ex.submit(paper_row, c, noise, s, rate_hz): c for c in CONFIGS for s in seeds}
        res: dict[str, list] = {}
        for f in cf.as_completed(futs):
            res.setdefault(futs[f].name, []).append(f.result())
    for c in CONFIGS:
        rs = res[c.name]
        row = {k: rs[0][k] for k in ("config", "alpha", "velocity")}
        for key in ("tilt_std_deg", "roll_std_deg", "rmse_hold_m", "rmse_spiral_m"):
            row[key] = float(np.mean([r[key] for r in rs]))
        row["diverged"] = any(r["diverged"] for r in rs)
        rows.append(row)
    return rows


# ------------------------------------------------------------------------------------ output
def markdown(paper, plant, noise) -> str:
    out = []
    if paper:
        out.append(f"Paper model, state noise {noise[0]:g} m / {noise[1]:g} m/s per tick "
                   "(the rule for the x500 vehicle file and that noise):\n")
        out.append("| configuration | alpha | velocity | tilt std in hold | RMSE hold | RMSE spiral |")
        out.append("|---|---|---|---|---|---|")
        for r in paper:
            out.append(f"| {r['config']} | {r['alpha']:.3f} | {r['velocity']} | {r['tilt_std_deg']:.2f} deg "
                       f"| {r['rmse_hold_m'] * 1e3:.1f} mm | {r['rmse_spiral_m'] * 1e3:.1f} mm"
                       + (" (diverged)" if r["diverged"] else "") + " |")
        out.append("")
    if plant:
        out.append("Plant in process (roll / pitch command std in holds, calm; RMSE after take-off, "
                   "helix with the case-1 disturbance, against the estimate and against the truth):\n")
        out.append("| airframe | configuration | alpha | velocity | hold roll / pitch std | RMSE helix | "
                   "RMSE hold mission | truth RMSE helix | truth RMSE hold mission | "
                   "> 0.2 Hz: RMSE / truth RMSE helix | > 0.2 Hz: RMSE / truth RMSE hold mission |")
        out.append("|---|---|---|---|---|---|---|---|---|---|---|")
        for r in plant:
            vel = r["velocity"] + (f" {r['fuse_tau_s']:g} s" if r["velocity"] == "fused" else "")
            out.append(f"| {r['airframe']} | {r['config']} | {r['alpha']:.3f} | {vel} | "
                       f"{r['roll_std_deg']:.2f} / {r['pitch_std_deg']:.2f} deg | {r['rmse_m'] * 1e3:.1f} mm | "
                       f"{r['rmse_hold_mission_m'] * 1e3:.1f} mm | {r['rmse_truth_m'] * 1e3:.1f} mm | "
                       f"{r['rmse_truth_hold_mission_m'] * 1e3:.1f} mm | "
                       f"{r['rmse_hp_m'] * 1e3:.1f} / {r['rmse_truth_hp_m'] * 1e3:.1f} mm | "
                       f"{r['rmse_hp_hold_mission_m'] * 1e3:.1f} / {r['rmse_truth_hp_hold_mission_m'] * 1e3:.1f} mm |")
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    p.add_argument("--tables", default="paper,plant", help="paper, plant or both")
    p.add_argument("--airframes", default=",".join(PLANT_AIRFRAMES))
    p.add_argument("--seeds", default="1,2", help="comma-separated seeds")
    p.add_argument("--noise", default="0.01,0.02", help="paper model: position m, velocity m/s")
    p.add_argument("--rate-hz", type=float, default=30.0, help="paper model: control and noise rate")
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--all-configs", action="store_true", help="every row on every airframe")
    p.add_argument("--grid", action="store_true", help="plant: the velocity x lead x prediction x "
                   "alpha grid (GRID_ALPHAS) instead of the configurations")
    p.add_argument("--only", default=None, help="comma-separated row names (of the grid with --grid)")
    p.add_argument("--out", default=None, help="JSON file")
    p.add_argument("--markdown", default=None, help="markdown file")
    a = p.parse_args(argv)
    os.environ.setdefault("MPLBACKEND", "Agg")
    tables = set(a.tables.split(","))
    seeds = [int(s) for s in a.seeds.split(",")]
    noise = tuple(float(x) for x in a.noise.split(","))
    t0 = time.monotonic()
    paper = paper_table(noise, seeds, a.rate_hz, a.jobs) if "paper" in tables else []
    rows = None
    if a.grid or a.only:
        rows = grid_configs() if a.grid else CONFIGS
        if a.only:
            keep = set(a.only.split(","))
            rows = tuple(c for c in rows if c.name in keep)
    plant = plant_table(a.airframes.split(","), seeds, a.jobs, a.all_configs, rows) if "plant" in tables else []
    text = markdown(paper, plant, noise)
    print(text)
    for r in plant:
        if r["airframe"] in SIH_LIKE and r["config"] == "rule":
            ok = max(r["roll_std_deg"], r["pitch_std_deg"]) <= TARGET_HOLD_STD_DEG
            print(f"{r['airframe']}: rule's hold std {max(r['roll_std_deg'], r['pitch_std_deg']):.2f} deg "
                  f"{'<=' if ok else '>'} {TARGET_HOLD_STD_DEG:g} deg")
    print(f"({time.monotonic() - t0:.0f} s)")
    if a.out:
        Path(a.out).parent.mkdir(parents=True, exist_ok=True)
        Path(a.out).write_text(json.dumps({"paper": paper, "plant": plant, "noise": noise, "seeds": seeds},
                                          indent=1))
    if a.markdown:
        Path(a.markdown).parent.mkdir(parents=True, exist_ok=True)
        Path(a.markdown).write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
