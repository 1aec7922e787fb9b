"""Reliability sweeps: fly the fault helix against ``sitl-plant`` under link latency, packet loss
and telemetry blackouts, and print the "Reliability" table (markdown) plus a JSON file.

Usage::

    python scripts/reliability.py --out runs/reliability          # full sweep, ~3 min at x2
    python scripts/reliability.py --quick                          # 3 flights, a smoke check

For every flight: the outcome (completed, or the supervisor's fault), tracking RMSE and peak
error after take-off (the runtime's own log), and from the plant's ground-truth log the time from
the start of a blackout until the vehicle was in a holding mode, how far it moved from there, and
whether it stayed inside the geofence.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from tests.faults.harness import (  # noqa: E402
    FENCE_RADIUS_M,
    HELD_MODES,
    fly_inprocess,
    hold_time_after,
)

LATENCIES_MS = (0, 25, 50, 100, 150, 200)
LOSSES = (0.0, 0.05, 0.10, 0.20, 0.30)
BLACKOUTS_S = (0.5, 2.0, 10.0)
BLACKOUT_AT_S = 9.0  # plant time: in the helix (armed ~3 s, take-off over by ~6 s)
RMSE_BOUND_M = 0.35  # the loopback tracking bound of the runtime's flight tests


def _drift_after(res, t_s: float) -> float:
    """Largest horizontal+vertical distance from the position at ``t_s`` to any later one [m]."""
    tr = res.truth
    t = tr["t_s"]
    i0 = int(np.searchsorted(t, t_s))
    if i0 >= t.size:
        return math.nan
    p = np.column_stack([tr["x_ned_m"], tr["y_ned_m"], tr["z_ned_m"]])
    return float(np.max(np.linalg.norm(p[i0:] - p[i0], axis=1)))


def _min_height_after(res, t_s: float) -> float:
    """Lowest true height above the start point from ``t_s`` until the vehicle is held [m]."""
    tr = res.truth
    t = tr["t_s"]
    t_held = t_s + hold_time_after(res, t_s)
    m = (t >= t_s) & (t <= t_held if math.isfinite(t_held) else True)
    return float(np.min(-(tr["z_ned_m"][m] - tr["z_ned_m"][0]))) if np.any(m) else math.nan


def _inside_fence(res) -> bool:
    tr = res.truth
    r = np.hypot(tr["x_ned_m"] - tr["x_ned_m"][0], tr["y_ned_m"] - tr["y_ned_m"][0])
    return bool(np.max(r) <= FENCE_RADIUS_M)


def _row(kind: str, value: str, res, t_fault: float | None) -> dict:
    tr = res.summary["tracking"]
    row = {
        "fault": kind,
        "value": value,
        "outcome": "completed" if res.error is None else (res.summary.get("fault") or {}).get("kind", "failed"),
        "error": res.error,
        "rmse_m": tr.get("rmse_m"),
        "peak_m": tr.get("peak_m"),
        "rtt_p50_ms": res.summary["link"]["rtt_ms_p50"],
        "final_mode": str(res.truth["mode"][-1]),
        "inside_fence": _inside_fence(res),
        "landed": bool(res.truth["armed"][-1] == 0 and res.truth["on_ground"][-1] == 1),
    }
    if t_fault is not None:
        row["time_to_hold_s"] = hold_time_after(res, t_fault)
        row["drift_after_fault_m"] = _drift_after(res, t_fault)
        row["min_height_until_held_m"] = _min_height_after(res, t_fault)
        modes = [m for m in res.modes_after(t_fault) if m in HELD_MODES]
        row["held_by"] = modes[0] if modes else None
    return row


def _fmt(v, digits=2) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


def markdown(rows: list[dict], survived: dict, speed: float, mission: str = "helix.yaml") -> str:
    """The "Reliability" table."""
    out = [
        f"`{mission}` (take-off to 1 m, 8 s of a 0.5 m spiral, land) against sitl-plant at x{speed:g}; "
        "latency and loss apply to both directions; a blackout drops everything both ways.",
        "",
        "| fault | value | outcome | RMSE [m] | peak [m] | RTT p50 [ms wall] | fault -> hold [s] | held by | "
        "drift after fault [m] | lowest height until held [m] | in fence | end |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        end = "landed" if r["landed"] else r["final_mode"]
        out.append(
            f"| {r['fault']} | {r['value']} | {r['outcome']} | {_fmt(r['rmse_m'])} | {_fmt(r['peak_m'])} | "
            f"{_fmt(r['rtt_p50_ms'], 0)} | {_fmt(r.get('time_to_hold_s'))} | {r.get('held_by') or '-'} | "
            f"{_fmt(r.get('drift_after_fault_m'))} | {_fmt(r.get('min_height_until_held_m'))} | "
            f"{_fmt(r['inside_fence'])} | {end} |"
        )
    out += [
        "",
        f"Largest one-way latency flown to completion with RMSE <= {RMSE_BOUND_M} m: "
        f"{_fmt(survived['latency_ms'], 0)} ms; largest loss: {_fmt(survived['loss_pct'], 0)} %.",
    ]
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Run the sweeps; return the exit code."""
    from rich.progress import Progress

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=None, help="directory for reliability.json / reliability.md")
    p.add_argument("--speed", type=float, default=2.0, help="plant speed factor (default 2)")
    p.add_argument("--quick", action="store_true", help="one flight per sweep")
    p.add_argument("--mission", default="helix.yaml",
                   help="mission in tests/faults/missions (helix.yaml: paper gains; helix_soft.yaml: "
                        "the softer gains of the loopback missions)")
    args = p.parse_args(argv)
    lat = (100,) if args.quick else LATENCIES_MS
    loss = (0.10,) if args.quick else LOSSES
    bl = (2.0,) if args.quick else BLACKOUTS_S
    plan = [("latency", f"{v} ms", ["--latency-ms", str(v)], None) for v in lat]
    plan += [("loss", f"{v * 100:g} %", ["--loss", str(v)], None) for v in loss]
    plan += [("blackout", f"{v:g} s", ["--outage", f"{BLACKOUT_AT_S}:{v}"], BLACKOUT_AT_S) for v in bl]
    rows = []
    work = Path(tempfile.mkdtemp(prefix="reliability-"))
    t0 = time.monotonic()
    with Progress() as prog:
        task = prog.add_task("flights", total=len(plan))
        for i, (kind, value, plant_args, t_fault) in enumerate(plan):
            prog.update(task, description=f"{kind} {value}")
            res = fly_inprocess(work / f"{i:02d}", args.mission, plant_args=plant_args, speed=args.speed)
            rows.append(_row(kind, value, res, t_fault))
            prog.advance(task)

    def survived_of(kind, conv):
        ok = [conv(r) for r in rows if r["fault"] == kind and r["outcome"] == "completed"
              and r["rmse_m"] is not None and r["rmse_m"] <= RMSE_BOUND_M]
        return max(ok) if ok else None

    survived = {
        "latency_ms": survived_of("latency", lambda r: float(r["value"].split()[0])),
        "loss_pct": survived_of("loss", lambda r: float(r["value"].split()[0])),
    }
    md = markdown(rows, survived, args.speed, args.mission)
    print(md)
    print(f"{len(rows)} flights in {time.monotonic() - t0:.0f} s; logs in {work}", file=sys.stderr)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "reliability.md").write_text(md)
        (out / "reliability.json").write_text(json.dumps(
            {"speed": args.speed, "mission": args.mission, "rmse_bound_m": RMSE_BOUND_M, "survived": survived, "flights": rows},
            indent=2, default=str) + "\n")
        print(f"wrote {out / 'reliability.md'} and {out / 'reliability.json'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
