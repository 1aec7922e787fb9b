"""Today's loop against the robust one on the airframe family, in-process or over MAVLink.

    python scripts/robust_family.py inprocess [--tags clean lat offset] [--airframes ...]
    python scripts/robust_family.py mavlink  [--out runs/robust-family] [--airframes ...]

Each airframe flies the shipped helix mission with case-1 disturbance and a vehicle section
for that airframe: "today" is the configuration shipped before the robust loop (the paper's
observer, the soft FxT set, no loop section); "robust" is the shipped configuration with gains
from ``offboard_fxt.control.tuning.flight_gains`` for the airframe's motor lag and attitude time
constant. In-process flights use ``tests/control/harness.py`` (plant + the airframe's reporting
model + optional link impairments: ``lat`` = 20 ms state and 20 ms setpoint delay with 2 %
loss each way; ``offset`` = a start 1.04 m from the reference); MAVLink flights use
``offboard-fxt demo`` at x1 (``--latency-ms 20 --loss 0.02`` for ``lat``). One JSON line per
flight on stdout.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import os
import re
import subprocess
import sys
import tempfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from offboard_fxt.control.tuning import flight_gains  # noqa: E402
from tests.control.harness import Impairments, _peak_db, airframe, fly, plan_for  # noqa: E402

SHIPPED = os.path.join(ROOT, "offboard_fxt/examples/missions/paper_helix.yaml")

# airframe -> (plant airframe, overrides, attitude time constant [s], autopilot). The attitude
# time constants are the 63 % rise of a 5 deg tilt step on the plant (x500 0.163 s, SIH quadx
# 0.175 s, ArduCopter-like 0.22 s, 80 ms motors 0.17 s).
FAMILY = {
    "x500": ("x500", {}, 0.16, "px4"),
    "sih_quadx": ("sih_quadx", {}, 0.175, "px4"),
    "arducopter_quad": ("arducopter_quad", {}, 0.22, "ardupilot"),
    "lag80_tw1.6": ("x500", dict(motor_tau_up_s=0.08, motor_tau_down_s=0.08, hover_thrust=0.625),
                    0.17, "px4"),
}

TODAY = dict(
    gains=dict(c1=1.0, c2=1.0, b=0.5, delta=0.3, k1=1.0, k2=1.0, br=0.5, k3=0.3, eps=0.2),
    observer=dict(tp_s=2.0, p=0.5, eps_o=0.005, gamma=200.0, mu=0.001, k0=0.0),
    loop={},
)


def robust_config(frame, attitude_tau_s: float) -> dict:
    lag = 0.5 * (frame.motor_tau_up_s + frame.motor_tau_down_s)
    noise = max(0.02, float(np.max(frame.estimate.vel_noise_std_m_s))) if frame.estimate else 0.02
    fg = flight_gains(lag, attitude_tau_s, velocity_noise_m_s=noise)
    return dict(gains=dataclasses.asdict(fg.gains), observer=dataclasses.asdict(fg.observer),
                loop=dict(thrust_lag=True, predict=True, takeoff_gate=True),
                vehicle=dict(attitude_tau_s=attitude_tau_s), bound_s=fg.theorem6_bound_s)


def inprocess(args) -> None:
    tags = {"clean": (Impairments(), {}),
            "lat": (Impairments(state_delay_s=0.02, setpoint_delay_s=0.02, loss=0.02), {}),
            "offset": (Impairments(), dict(initial_offset_m=(0.6, -0.6, 0.6)))}
    keys = ["rmse_after_takeoff_m", "rmse_tracking_m", "peak_after_takeoff_m", "sat_frac",
            "khat_max", "takeoff_overshoot_m", "thrust_std_frac", "thrust_peak_db",
            "thrust_peak_hz", "tilt_peak_db", "tilt_peak_hz", "compute_p99_ms"]
    for mode in args.modes:
        for tag in args.tags:
            imp, kw = tags[tag]
            for name in args.airframes:
                base, changes, att, _ = FAMILY[name]
                fr = airframe(base, **changes)
                cfg = dict(TODAY) if mode == "today" else robust_config(fr, att)
                cfg.pop("bound_s", None)
                m = fly(plan_for(SHIPPED, fr, **cfg), fr, imp, **kw)["metrics"]
                print(json.dumps({"mode": mode, "tag": tag, "airframe": name,
                                  **{k: round(m.get(k, math.nan), 5) for k in keys}}), flush=True)


def _mission_file(mode: str, name: str, tmp: str) -> tuple[str, str]:
    """A mission YAML for ``name`` (and the airframe argument for the plant)."""
    base, changes, att, _ = FAMILY[name]
    af_arg = base
    if changes:
        text = open(os.path.join(ROOT, "sitl_plant/airframes", base + ".yaml")).read()
        for k, v in changes.items():
            text = re.sub(rf"^{k}:\s*[0-9.]+", f"{k}: {v}", text, flags=re.M)
        af_arg = os.path.join(tmp, name + ".yaml")
        with open(af_arg, "w") as fh:
            fh.write(text)
    s = open(SHIPPED).read().replace("  airframe: x500 ", f"  airframe: {af_arg} ")
    s = s.replace("attitude_tau_s: 0.16 ", f"attitude_tau_s: {att} ")
    if mode == "robust":
        g = robust_config(airframe(base, **changes), att)["gains"]
        gs = "{" + ", ".join(f"{k}: {v:.4g}" for k, v in g.items()) + "}"
        s = re.sub(r"  gains: \{[^}]*\}", "  gains: " + gs, s)
    else:
        g = TODAY["gains"]
        s = re.sub(r"  gains: \{[^}]*\}", "  gains: {" + ", ".join(f"{k}: {v}" for k, v in g.items()) + "}", s)
        s = re.sub(r"observer: \{[^}]*\}\n", "observer: {tp_s: 2.0, p: 0.5, eps_o: 0.005, gamma: 200.0, "
                   "mu: 0.001, k0: 0.0}\n", s)
        s = re.sub(r"loop: \{[^}]*\}\n", "", s)
    path = os.path.join(tmp, f"{mode}_{name}.yaml")
    with open(path, "w") as fh:
        fh.write(s)
    return path, af_arg


def analyze(run_dir: str) -> dict:
    """Figures of one ``offboard-fxt demo`` run from its flight.csv and summary.json."""
    def num(x):
        try:
            return float(x)
        except (TypeError, ValueError):
            return math.nan
    with open(os.path.join(run_dir, "summary.json")) as fh:
        s = json.load(fh)
    with open(os.path.join(run_dir, "flight.csv")) as fh:
        rows = [r for r in csv.DictReader(ln for ln in fh if not ln.startswith("#")) if r["segment"]]
    if not rows:
        return {"ok": s["ok"], "error": s.get("error")}
    seg = np.array([r["segment"].split(":")[1] for r in rows])
    e = np.linalg.norm(np.array([[num(r["ex_m"]), num(r["ey_m"]), num(r["ez_m"])] for r in rows]), axis=1)
    thr = np.array([num(r["thrust_norm"]) for r in rows])
    tilt = np.degrees(np.arccos(np.cos([num(r["roll_cmd_rad"]) for r in rows])
                                * np.cos([num(r["pitch_cmd_rad"]) for r in rows])))
    sat = np.array([r["saturated"] in ("True", "true", "1") for r in rows])
    kh = np.array([[num(r.get(k)) for k in ("khat_x", "khat_y", "khat_z")] for r in rows])
    t = np.array([num(r["t_s"]) for r in rows])
    trk = np.isin(seg, ["helix", "hold", "line"])
    idx = np.nonzero(seg == "takeoff")[0]
    trk[: idx[-1] + 1 if idx.size else 0] = False
    fs = 1.0 / float(np.median(np.diff(t)))
    tp, tf = _peak_db(thr[trk], fs)
    ap, af = _peak_db(tilt[trk], fs)
    return dict(ok=s["ok"], rmse_after_takeoff_m=s["tracking"]["rmse_m"],
                rmse_tracking_m=float(np.sqrt(np.mean(e[trk] ** 2))),
                sat_pct=100 * float(np.mean(sat)),
                thrust_std_pct=100 * float(np.std(thr[trk]) / np.median(thr[trk])),
                thrust_peak_db=tp, thrust_peak_hz=tf, tilt_peak_db=ap, tilt_peak_hz=af,
                khat_max=float(np.nanmax(kh)) if np.isfinite(kh).any() else math.nan,
                takeoff_overshoot_m=s["takeoff"]["overshoot_m"], takeoff_rmse_m=s["takeoff"]["rmse_m"],
                takeoff_peak_m=s["takeoff"]["peak_m"])


def mavlink(args) -> None:
    tmp = tempfile.mkdtemp(prefix="robust-family-")
    for mode in args.modes:
        for tag in args.tags:
            for name in args.airframes:
                mission, af = _mission_file(mode, name, tmp)
                out = os.path.join(args.out, f"{mode}_{tag}_{name}")
                cmd = [sys.executable, "-m", "offboard_fxt.cli", "demo", "--quiet", "--mission", mission,
                       "--airframe", af, "--autopilot", FAMILY[name][3], "--out", out]
                if tag == "lat":
                    cmd += ["--latency-ms", "20", "--loss", "0.02"]
                subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ, PYTHONPATH=ROOT))
                try:
                    res = analyze(out)
                except (OSError, KeyError, ValueError) as exc:
                    res = {"ok": False, "error": f"no log ({exc})"}
                print(json.dumps({"mode": mode, "tag": tag, "airframe": name,
                                  **{k: (round(v, 5) if isinstance(v, float) else v) for k, v in res.items()}}),
                      flush=True)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("where", choices=("inprocess", "mavlink"))
    p.add_argument("--modes", nargs="+", default=["today", "robust"], choices=("today", "robust"))
    p.add_argument("--tags", nargs="+", default=["clean", "lat", "offset"], choices=("clean", "lat", "offset"))
    p.add_argument("--airframes", nargs="+", default=list(FAMILY), choices=list(FAMILY))
    p.add_argument("--out", default="runs/robust-family")
    args = p.parse_args()
    if args.where == "inprocess":
        inprocess(args)
    else:
        args.tags = [t for t in args.tags if t != "offset"]
        mavlink(args)


if __name__ == "__main__":
    main()
