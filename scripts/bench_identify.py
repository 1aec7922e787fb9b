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

With ``--helix``, each airframe's identified vehicle section (from its first latency's flight,
written as ``<name>-identified.yaml`` beside the table) then flies the shipped helix
(``paper_helix.yaml`` with that vehicle section, ``gains: auto``, ``observer: auto``, the case-1
disturbance) over MAVLink at ``--helix-speed``, measured by ``scripts/bench_robust.py``'s own
flight and metrics (:func:`bench_robust.fly_job`), next to the same flight with the bundled
vehicle file (``offboard_fxt/examples/vehicles/NAME.yaml``) where there is one.

Usage::

    python scripts/bench_identify.py [--speed 2] [--airframes "x500;sih_quadx;family:lag=0.1"] [--latency 0,20] [--out FILE]
    python scripts/bench_identify.py --speed 2 --helix --helix-speed 1 --port-base 19000   # the README's tables
    python scripts/bench_identify.py --reuse --out runs/bench_identify.md      # re-fit the flights already flown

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

import yaml  # noqa: E402

from tests.identify.plant_truth import motor_lag_truth, plant_truth, transport_truth  # noqa: E402

DEFAULT_AIRFRAMES = ("x500;sih_quadx;arducopter_quad@ardupilot;family:lag=0.01,tw=3,mass=0.5;"
                     "family:lag=0.05,tw=1.6,mass=2;family:lag=0.1,tw=2,mass=1.5")
"""The bundled airframes and three generated ones spanning motor lag 10-100 ms."""


def fly_case(airframe: str, autopilot: str, latency_ms: float, speed: float, out_dir: Path,
             extra_plant_args: list[str] | None = None, vehicle_file: Path | None = None,
             reuse: bool = False) -> dict:
    """One identification flight on a plant subprocess; the identified values and flight time.
    ``reuse``: analyse the flight already in ``out_dir`` instead of flying."""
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
    if reuse:
        summary = json.loads((out_dir / "summary.json").read_text())
        err = summary.get("error")
    else:
        with PlantProcess(f"udp:{plant_port}:127.0.0.1:{port}", args, log_file=out_dir / "plant.log"):
            link = PymavlinkLink(f"udpin://127.0.0.1:{port}")
            summary, exc = fly_identification(link, _vehicle(airframe), out_dir, base_dir=base)
            err = str(exc) if exc is not None else None
    wall = json.loads((out_dir / "link.json").read_text()).get("wall_s", math.nan) if reuse else (
        time.monotonic() - t_wall)
    ident = identify_log(out_dir)
    vals = identified_values(ident)
    vehicle = None
    if vehicle_file is not None and ident.vertical is not None:
        from offboard_fxt.identify.report import flight_gains, vehicle_section, write_vehicle_yaml
        from sitl_plant.airframe import load_airframe

        af = load_airframe(airframe)  # the user knows the mass; the rest is identified
        vehicle = vehicle_section(ident, mass_kg=af.mass_kg, g_m_s2=af.g_m_s2)
        write_vehicle_yaml(vehicle_file, ident, vehicle, flight_gains(ident, af.g_m_s2))
    phases = {p["phase"]: p["t_vehicle_s"] for p in (summary or {}).get("phases", [])}
    t_fly = phases.get("autoland", math.nan) - phases.get("takeoff", math.nan)
    return {"values": vals, "error": err, "flight_s": t_fly, "wall_s": wall,
            "att_tau": ident.attitude_tau_s, "att_dead": ident.attitude_dead_time_s,
            "vehicle": vehicle,
            "transport_s": transport_truth(out_dir / "flight.csv", out_dir / "plant" / "setpoints.csv"),
            "motor_lag_s": motor_lag_truth(airframe, out_dir / "plant")}


def _vehicle(airframe: str) -> dict:
    """The vehicle section flown: a bundled airframe by name; a generated one as a user with a new
    vehicle would start: its mass and a hover-thrust guess of 0.5."""
    if not airframe.startswith("family:"):
        return {"airframe": airframe}
    from sitl_plant.airframe import load_airframe

    return {"mass_kg": load_airframe(airframe).mass_kg, "hover_thrust": 0.5}


def _bench_robust():
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_robust", Path(__file__).with_name("bench_robust.py"))
    mod = importlib.util.module_from_spec(spec)
    sys.modules["bench_robust"] = mod  # its dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def helix_flights(cases: list[tuple[str, str, dict]], speed: float, log_root: Path,
                  port_base: int | None) -> list[dict]:
    """The shipped helix with each identified vehicle section and, where one is bundled, the
    bundled vehicle file: ``cases`` = (airframe, autopilot, identified vehicle section)."""
    br = _bench_robust()
    mission = yaml.safe_load((br.ROOT / "offboard_fxt" / "examples" / "missions" / "paper_helix.yaml").read_text())
    out = []
    for name, autopilot, vehicle in cases:
        configs = [("identified", vehicle)]
        if (br.VEHICLES_DIR / f"{name}.yaml").exists():
            configs.append(("bundled", {"airframe": name, "max_tilt_deg": 35.0}))
        for config, veh in configs:
            doc = {**mission, "vehicle": dict(veh), "controller": {"name": "fxt", "gains": "auto"},
                   "observer": "auto"}
            doc["vehicle"].setdefault("max_tilt_deg", 35.0)
            job = {"mission": "paper_helix", "case": "main", "config": config, "controller": "fxt",
                   "airframe": {"name": name.replace(":", "_").replace(",", "_").replace("=", ""),
                                "plant": name, "autopilot": autopilot},
                   "speed": speed, "in_process": False, "log_root": str(log_root),
                   "mission_yaml": yaml.safe_dump(doc, sort_keys=False), "port_base": port_base}
            try:
                r = br.fly_job(job)
            except Exception as exc:  # one broken flight must not lose the others
                r = {"completed": False, "error": f"{type(exc).__name__}: {exc}", "rmse_m": math.nan}
            r.update(airframe=name, config=config, vehicle=veh)
            out.append(r)
            to = r.get("takeoff") or {}
            print(json.dumps({"helix": config, "airframe": name, "completed": r.get("completed"),
                              "rmse_m": r.get("rmse_m"), "saturated_pct": r.get("saturated_pct"),
                              "takeoff_overshoot_m": to.get("overshoot_m"), "error": r.get("error")}), flush=True)
    return out


def helix_table(flights: list[dict]) -> str:
    """Markdown: per airframe, the helix with the identified and the bundled vehicle section."""
    lines = ["| airframe | vehicle section | completed | RMSE after take-off mm | saturated % "
             "| take-off overshoot mm | thrust std % hover |", "|" + "---|" * 7]
    for r in flights:
        to = r.get("takeoff") or {}

        def mm(x):
            return f"{1e3 * x:.1f}" if isinstance(x, (int, float)) and math.isfinite(x) else "-"

        def pc(x):
            return f"{x:.2f}" if isinstance(x, (int, float)) and math.isfinite(x) else "-"

        lines.append(f"| {r['airframe']} | {r['config']} | {'y' if r.get('completed') else 'N'} "
                     f"| {mm(r.get('rmse_m'))} | {pc(r.get('saturated_pct'))} | {mm(to.get('overshoot_m'))} "
                     f"| {pc(r.get('thrust_std_pct_hover'))} |")
    return "\n".join(lines) + "\n"


def _loop_delay(truth: dict, transport_s: float, timing: str | None) -> float:
    """What the loop adds to the plant's own dead time [s]: the estimate's delay and, for commands
    timed by their state, the measured transport; timed by their onset on the vehicle, the
    estimate's hold (half its refresh period) instead."""
    return truth["report_delay_s"] + (truth["report_hold_s"] if timing == "onset" else transport_s)


def _v(d, *keys):
    try:
        for k in keys:
            d = d[k]
        return float(d)
    except (KeyError, TypeError):
        return math.nan


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--airframes", default=DEFAULT_AIRFRAMES,
                    help="semicolon-separated airframe names (NAME[@ardupilot]; family:... allowed)")
    ap.add_argument("--latency", default="0,20", help="comma-separated one-way latencies [ms]")
    ap.add_argument("--speed", type=float, default=2.0)
    ap.add_argument("--out", default="runs/bench_identify.md")
    ap.add_argument("--json", default=None, help="also write the raw results here")
    ap.add_argument("--helix", action="store_true",
                    help="then fly the shipped helix with each identified vehicle section (and the bundled one)")
    ap.add_argument("--helix-speed", type=float, default=1.0, help="plant speed-up of the helix flights")
    ap.add_argument("--reuse", action="store_true",
                    help="analyse the identification flights already under OUT's directory instead of flying")
    ap.add_argument("--port-base", type=int, default=None, metavar="PORT",
                    help="helix flights: UDP ports from PORT (40 of them) instead of any free ones")
    a = ap.parse_args(argv)
    os.environ.setdefault("MPLBACKEND", "Agg")
    rows, raw, helix_cases = [], [], []
    root = Path(a.out).parent / "bench_identify"
    for spec in a.airframes.split(";"):
        name, _, ap_name = spec.partition("@")
        autopilot = ap_name or "px4"
        truth = plant_truth(name, autopilot)
        for lat in (float(x) for x in a.latency.split(",")):
            d = root / f"{name.replace(':', '_').replace(',', '_').replace('=', '')}-{autopilot}-{lat:g}ms"
            first = not any(c[0] == name for c in helix_cases)
            vfile = Path(a.out).parent / f"{name.replace(':', '_').replace(',', '_').replace('=', '')}-identified.yaml"
            r = fly_case(name, autopilot, lat, a.speed, d, vehicle_file=vfile if (first and a.helix) else None,
                         reuse=a.reuse)
            if first and a.helix and r["vehicle"] is not None:
                helix_cases.append((name, autopilot, r["vehicle"]))
            v = r["values"]
            hov = _v(v, "vertical", "hover_thrust", "value")
            lag = _v(v, "vertical", "lag_s", "value")
            thd = _v(v, "vertical", "dead_time_s", "value")
            tau = r["att_tau"]
            link = _v(v, "link_delay_s", "value")
            tau_true = 0.5 * (truth["roll_tau_s"] + truth["pitch_tau_s"])
            def loop(timing, truth=truth, r=r):
                return _loop_delay(truth, r["transport_s"], timing)

            dead_true = 0.5 * (truth["roll_dead_time_s"] + truth["pitch_dead_time_s"]) + loop(
                v.get("attitude_timing"))
            row = {
                "airframe": name, "autopilot": autopilot, "latency_ms": lat,
                "hover": hov, "hover_true": truth["hover_thrust"],
                "lag_ms": lag * 1e3, "lag_true_ms": r["motor_lag_s"] * 1e3,
                "lag_inprocess_ms": truth["lag_s"] * 1e3,
                "thrust_dead_ms": thd * 1e3,
                "thrust_dead_true_ms": (truth["thrust_dead_time_s"] + loop(v.get("thrust_timing"))) * 1e3,
                "thrust_timing": v.get("thrust_timing", "state"), "attitude_timing": v.get("attitude_timing", "state"),
                "lag_velocity_ms": _v(v, "vertical", "lag_from_velocity_s", "value") * 1e3,
                "lag_velocity_std_ms": _v(v, "vertical", "lag_from_velocity_s", "std") * 1e3,
                "lag_accel_ms": _v(v, "vertical", "lag_from_accelerometer_s", "value") * 1e3,
                "lag_accel_std_ms": _v(v, "vertical", "lag_from_accelerometer_s", "std") * 1e3,
                "lag_std_ms": _v(v, "vertical", "lag_s", "std") * 1e3,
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
    helix = []
    if a.helix:
        helix = helix_flights(helix_cases, a.helix_speed, root / "helix", a.port_base)
        text += (f"\nThe shipped helix (case-1 disturbance, MAVLink x{a.helix_speed:g}), identified vehicle "
                 "section against the bundled vehicle file:\n\n" + helix_table(helix))
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(text)
    if a.json:
        Path(a.json).write_text(json.dumps({"identify": raw, "helix": helix}, indent=1, default=str))
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
