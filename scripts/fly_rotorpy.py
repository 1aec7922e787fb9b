#!/usr/bin/env python3
"""Fly the paper's spiral on rotorpy (``cmd_ctatt``) in wind: the recommended loop built from each
rotorpy vehicle's parameters against rotorpy's own SE(3) controller, on an x500-like quad and
rotorpy's PX4 SIH 1 kg set, in the five wind cases of
:data:`offboard_fxt.integrations.rotorpy.WIND_CASES`.

Each flight writes ``sim``'s files under ``OUT/VEHICLE/WIND/CONTROLLER/``: ``log.csv``,
``metrics.json`` (control-law.md section 14) and the figures; ``OUT/summary.json`` and the printed
table give the RMSE after 5 s of both controllers, their ratio, and the FxT step's cost.

Usage: ``python scripts/fly_rotorpy.py --out DIR [--vehicles x500,sih_quadx] [--winds NAME,...]
[--duration 20] [--dt 0.01] [--seed 3] [--no-figures]`` (needs ``pip install "offboard-fxt[rotorpy]"``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path

import numpy as np

os.environ.setdefault("MPLBACKEND", "Agg")

from offboard_fxt.integrations import rotorpy as R  # noqa: E402
from offboard_fxt.sim.scenario import PAPER_REFERENCE  # noqa: E402


def _json(obj):
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    if isinstance(obj, dict):
        return {k: _json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_json(v) for v in obj]
    if isinstance(obj, np.floating | np.integer):
        return _json(obj.item())
    return obj


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--vehicles", default=",".join(R.VEHICLES))
    ap.add_argument("--winds", default=",".join(R.WIND_CASES))
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--dt", type=float, default=0.01)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--no-figures", action="store_true")
    args = ap.parse_args()
    try:
        R.require_rotorpy()
    except ImportError as exc:
        raise SystemExit(f"fly_rotorpy: {exc}") from None
    from offboard_fxt.sim.figures import run_figures

    out = Path(args.out)
    rows = []
    for vehicle in [v.strip() for v in args.vehicles.split(",") if v.strip()]:
        params = R.vehicle_params(vehicle)
        for wind in [w.strip() for w in args.winds.split(",") if w.strip()]:
            row = {"vehicle": vehicle, "wind": wind, "wind_case": list(R.WIND_CASES[wind][1:])}
            for name in ("fxt", "se3"):
                # rotorpy's Dryden model draws from numpy's global generator: the same gusts for both
                np.random.seed(args.seed)  # noqa: NPY002
                ctrl = (R.FxtController(params, t_step=args.dt, reference=PAPER_REFERENCE)
                        if name == "fxt" else R.se3_controller(params))
                rec = R.fly(params, ctrl, PAPER_REFERENCE, wind=R.wind_profile(wind, args.dt),
                            duration_s=args.duration, t_step=args.dt)
                res = rec.to_sim_result({"controller": "fxt" if name == "fxt" else "geometric",
                                         "vehicle": vehicle, "wind": wind, "seed": args.seed})
                d = out / vehicle / wind / name
                d.mkdir(parents=True, exist_ok=True)
                m = res.metrics()
                m.update(rmse_after_5s_m=rec.rmse_after_m(5.0), diverged=rec.diverged,
                         vehicle=vehicle, wind=wind, controller=name)
                if name == "fxt":
                    c = np.asarray(ctrl.cost_s) * 1e6
                    m.update(step_p50_us=float(np.median(c)), step_p99_us=float(np.percentile(c, 99)))
                    row.update(step_p50_us=m["step_p50_us"], step_p99_us=m["step_p99_us"])
                res.to_csv(d / "log.csv")
                (d / "metrics.json").write_text(json.dumps(_json(m), indent=2))
                if not args.no_figures:
                    run_figures(res, d, label="FxT (offboard-fxt)" if name == "fxt" else "rotorpy SE(3)")
                row[f"{name}_rmse_mm"] = rec.rmse_after_m(5.0) * 1e3
                row[f"{name}_diverged"] = rec.diverged
            row["ratio"] = row["fxt_rmse_mm"] / row["se3_rmse_mm"]
            rows.append(row)
            print(f"{vehicle:10s} {wind:18s} FxT {row['fxt_rmse_mm']:6.2f} mm  SE(3) "
                  f"{row['se3_rmse_mm']:6.2f} mm  ratio {row['ratio']:.3f}  step p50 "
                  f"{row['step_p50_us']:.0f} us p99 {row['step_p99_us']:.0f} us", flush=True)
    (out / "summary.json").write_text(json.dumps(_json(rows), indent=2))
    print(f"wrote {out}/summary.json and one directory per flight")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
