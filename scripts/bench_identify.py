"""Benchmark of ``offboard-fxt identify`` on the bundled plant's airframes: identified against true.

For each airframe, autopilot dialect and link latency: fly the identification flight on a
``sitl-plant`` subprocess over real UDP, fit, and compare with the truth:

* hover thrust: the airframe file's ``hover_thrust`` (the command that produces m g);
* thrust lag: the true rotor thrust's first-order lag behind the setpoints the plant received in
  that flight (its truth and setpoint logs; the airframe's motor time constant where the motors
  are symmetric); the in-process value below is listed too;
* attitude time constant: the plant's own responses measured in-process
  (``SimVehicle``, no link, true state at 1 kHz, the same excitation open loop around hover)
  and fitted with the same models as the flight data (first order + dead time): no closed form
  exists for the attitude loop (P attitude -> PID rate -> mixer -> motor lag), and the motor lag
  is asymmetric (up/down) on some airframes; the airframe's motor time constants are listed too;
* link delay: the plant's ``--latency-ms`` (one way); loop dead time: the in-process dead time
  plus the reporting delay plus twice the latency.

Usage::

    python scripts/bench_identify.py [--speed 2] [--airframes "x500;sih_quadx;family:lag=0.1"] [--latency 0,20] [--out FILE]

Writes a markdown table (``--out``, default ``runs/bench_identify.md``) and prints it.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.identify.plant_truth import motor_lag_truth, plant_truth, transport_truth  # noqa: E402


def fly_case(airframe: str, autopilot: str, latency_ms: float, speed: float, out_dir: Path,
             extra_plant_args: list[str] | None = None) -> dict:
    """One identification flight on a plant subprocess; the identified values and flight time."""
    from offboard_fxt.identify.analyze import identify_log
    from offboard_fxt.identify.flight import fly_identification
    from offboard_fxt.identify.report import identified_values
    from offboard_fxt.link.pymavlink_link import PymavlinkLink
    from offboard_fxt.runtime.plant_process import PlantProcess, free_port

    port, plant_port = free_port(), free_port()
    args = ["--speed", str(speed), "--autopilot", autopilot, "--airframe", airframe,
            "--latency-ms", str(latency_ms), "--quiet", "--log", str(out_dir / "plant"),
            *(extra_plant_args or [])]
    base = str(Path(__file__).resolve().parents[1] / "offboard_fxt" / "examples" / "missions")
    t_wall = time.monotonic()
    with PlantProcess(f"udp:{plant_port}:127.0.0.1:{port}", args, log_file=out_dir / "plant.log"):
        link = PymavlinkLink(f"udpin://127.0.0.1:{port}")
        summary, err = fly_identification(link, _vehicle(airframe), out_dir, base_dir=base)
    wall = time.monotonic() - t_wall
    ident = identify_log(out_dir)
    vals = identified_values(ident)
    phases = {p["phase"]: p["t_vehicle_s"] for p in (summary or {}).get("phases", [])}
    t_fly = phases.get("autoland", math.nan) - phases.get("takeoff", math.nan)
    return {"values": vals, "error": err, "flight_s": t_fly, "wall_s": wall,
            "att_tau": ident.attitude_tau_s, "att_dead": ident.attitude_dead_time_s,
            "transport_s": transport_truth(out_dir / "flight.csv", out_dir / "plant" / "setpoints.csv"),
            "motor_lag_s": motor_lag_truth(airframe, out_dir / "plant")}


def _vehicle(airframe: str) -> dict:
    """The vehicle section flown: a bundled airframe by name; a generated one as a user with a new
    vehicle would start: its mass and a hover-thrust guess of 0.5."""
    if not airframe.startswith("family:"):
        return {"airframe": airframe}
    from sitl_plant.airframe import load_airframe

    return {"mass_kg": load_airframe(airframe).mass_kg, "hover_thrust": 0.5}


def _v(d, *keys):
    try:
        for k in keys:
            d = d[k]
        return float(d)
    except (KeyError, TypeError):
        return math.nan


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--airframes", default="x500;sih_quadx;arducopter_quad@ardupilot",
                    help="semicolon-separated airframe names (NAME[@ardupilot]; family:... allowed)")
    ap.add_argument("--latency", default="0,20", help="comma-separated one-way latencies [ms]")
    ap.add_argument("--speed", type=float, default=2.0)
    ap.add_argument("--out", default="runs/bench_identify.md")
    ap.add_argument("--json", default=None, help="also write the raw results here")
    a = ap.parse_args(argv)
    os.environ.setdefault("MPLBACKEND", "Agg")
    rows, raw = [], []
    root = Path(a.out).parent / "bench_identify"
    for spec in a.airframes.split(";"):
        name, _, ap_name = spec.partition("@")
        autopilot = ap_name or "px4"
        truth = plant_truth(name, autopilot)
        for lat in (float(x) for x in a.latency.split(",")):
            d = root / f"{name.replace(':', '_').replace(',', '_').replace('=', '')}-{autopilot}-{lat:g}ms"
            r = fly_case(name, autopilot, lat, a.speed, d)
            v = r["values"]
            hov = _v(v, "vertical", "hover_thrust", "value")
            lag = _v(v, "vertical", "lag_s", "value")
            thd = _v(v, "vertical", "dead_time_s", "value")
            tau = r["att_tau"]
            link = _v(v, "link_delay_s", "value")
            tau_true = 0.5 * (truth["roll_tau_s"] + truth["pitch_tau_s"])
            loop = truth["report_delay_s"] + r["transport_s"]  # what the vehicle adds beyond the plant
            dead_true = 0.5 * (truth["roll_dead_time_s"] + truth["pitch_dead_time_s"]) + loop
            row = {
                "airframe": name, "autopilot": autopilot, "latency_ms": lat,
                "hover": hov, "hover_true": truth["hover_thrust"],
                "lag_ms": lag * 1e3, "lag_true_ms": r["motor_lag_s"] * 1e3,
                "lag_inprocess_ms": truth["lag_s"] * 1e3,
                "thrust_dead_ms": thd * 1e3, "thrust_dead_true_ms": (truth["thrust_dead_time_s"] + loop) * 1e3,
                "transport_ms": r["transport_s"] * 1e3,
                "tau_ms": tau * 1e3, "tau_true_ms": tau_true * 1e3,
                "att_dead_ms": r["att_dead"] * 1e3, "att_dead_true_ms": dead_true * 1e3,
                "link_ms": link * 1e3, "link_true_ms": lat,
                "flight_s": r["flight_s"], "wall_s": r["wall_s"], "error": r["error"],
                "problems": v.get("problems", []),
            }
            row["ok_hover"] = abs(hov - truth["hover_thrust"]) <= 0.02
            row["ok_lag"] = abs(lag - r["motor_lag_s"]) <= 0.2 * r["motor_lag_s"]
            row["ok_tau"] = abs(tau - tau_true) <= 0.2 * tau_true
            row["ok_delay"] = abs(link * 1e3 - lat) <= 10 and abs(row["att_dead_ms"] - row["att_dead_true_ms"]) <= 10
            row["ok_time"] = r["flight_s"] < 60
            rows.append(row)
            raw.append({"row": row, "truth": truth, "identified": v})
            print(json.dumps({k: (round(x, 4) if isinstance(x, float) else x) for k, x in row.items()}), flush=True)
    head = ("| airframe | AP | lat ms | hover (true) | lag ms (true) | thrust dead ms (true) | att tau ms (true) "
            "| att dead ms (true) | link ms (true) | flight s | pass h/lag/tau/delay/time |")
    lines = [head, "|" + "---|" * 11]

    def ok(b):
        return "y" if b else "N"

    for r in rows:
        lines.append(
            f"| {r['airframe']} | {r['autopilot']} | {r['latency_ms']:g} | {r['hover']:.3f} ({r['hover_true']:.3f}) "
            f"| {r['lag_ms']:.1f} ({r['lag_true_ms']:.1f}) | {r['thrust_dead_ms']:.1f} ({r['thrust_dead_true_ms']:.1f}) "
            f"| {r['tau_ms']:.1f} ({r['tau_true_ms']:.1f}) | {r['att_dead_ms']:.1f} ({r['att_dead_true_ms']:.1f}) "
            f"| {r['link_ms']:.1f} ({r['link_true_ms']:g}) | {r['flight_s']:.1f} "
            f"| {ok(r['ok_hover'])}/{ok(r['ok_lag'])}/{ok(r['ok_tau'])}/{ok(r['ok_delay'])}/{ok(r['ok_time'])} |")
    text = "\n".join(lines) + "\n"
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(text)
    if a.json:
        Path(a.json).write_text(json.dumps(raw, indent=1, default=str))
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
