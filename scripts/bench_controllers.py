#!/usr/bin/env python3
"""Controller step time: one ``update`` (observer + position loop) per controller, in microseconds,
and its ratio to the ``pid`` step measured in the same run.

The states fed to the controllers are a recorded closed-loop flight of the paper's scenario
(case 2, 250 Hz ticks), so every branch a real flight takes is exercised. Prints one JSON line
per controller::

    {"bench": "controller_step", "controller": "fxt", "p50_us": ..., "mean_us": ..., "p99_us": ...,
     "ratio_to_pid_p50": ..., "calls": ..., "python": "3.11.7"}

``NAME+step`` times the whole per-tick :class:`~offboard_fxt.control.step.ControlStep` around
controller NAME (limits, thrust model, diagnostics), what every runtime runs.

Usage: ``python scripts/bench_controllers.py [--controllers fxt,ft,smc,pid,geometric,fxt+step] [--calls N]``
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

from offboard_fxt.control.step import ControlStep
from offboard_fxt.disturbances import make_disturbance
from offboard_fxt.frames import euler_zyx_to_quat
from offboard_fxt.link.thrust import ThrustModel
from offboard_fxt.sim.campaign import build_controller
from offboard_fxt.sim.closed_loop import run_closed_loop
from offboard_fxt.sim.scenario import PAPER_REFERENCE
from offboard_fxt.types import VehicleState


def recorded_states(duration_s: float, rate_hz: float) -> list[VehicleState]:
    """States of a case-2 FxT flight sampled at ``rate_hz`` (the controller tick times)."""
    ctrl = build_controller("fxt", mass_kg=2.0, g_m_s2=9.8)
    res = run_closed_loop(ctrl, PAPER_REFERENCE, duration_s,
                          disturbance=make_disturbance(2, duration_s, seed=1))
    step = max(1, int(round(1.0 / (rate_hz * res.dt_s))))
    out = []
    for k in range(0, len(res.t), step):
        e = res.euler[k]
        out.append(VehicleState(res.t[k], res.pos[k], res.vel[k], euler_zyx_to_quat(*e), res.rates[k]))
    return out


class _Step:
    """A controller run through the full per-tick :class:`ControlStep` (limits, thrust model)."""

    def __init__(self, ctrl):
        self.step = ControlStep(ctrl, ThrustModel(mass_kg=2.0, g_m_s2=9.8, hover_thrust=0.5), warm_up=False)

    def reset(self, s, r):
        self.step.reset(s, r)

    def update(self, t_s, s, r):
        return self.step.update(s, r)


def time_controller(label: str, states, refs, calls: int, warmup: int) -> np.ndarray:
    """Per-call wall time [us] of ``calls`` updates after ``warmup`` untimed ones
    (``NAME+step``: the whole :meth:`ControlStep.update` around controller NAME)."""
    name, _, via = label.partition("+")
    ctrl = build_controller(name, mass_kg=2.0, g_m_s2=9.8)
    if via == "step":
        ctrl = _Step(ctrl)
    ctrl.reset(states[0], refs[0])
    n = len(states)
    for k in range(warmup):
        i = k % n
        ctrl.update(states[i].t_s, states[i], refs[i])
    ctrl.reset(states[0], refs[0])
    dts = np.empty(calls)
    clock = time.perf_counter_ns
    for k in range(calls):
        i = k % n
        if i == 0 and k:
            ctrl.reset(states[0], refs[0])  # the time must not run backwards
        s, r = states[i], refs[i]
        t0 = clock()
        ctrl.update(s.t_s, s, r)
        dts[k] = clock() - t0
    return dts / 1000.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", default="fxt,ft,smc,pid,geometric,geometric-obs,fxt+step,pid+step")
    ap.add_argument("--calls", type=int, default=5000)
    ap.add_argument("--warmup", type=int, default=500)
    ap.add_argument("--rounds", type=int, default=3,
                    help="interleaved rounds; the per-controller figure is the best round's")
    args = ap.parse_args()
    labels = [c.strip() for c in args.controllers.split(",") if c.strip()]
    if "pid" not in labels:
        labels.append("pid")
    states = recorded_states(20.0, 250.0)
    refs = [PAPER_REFERENCE(s.t_s) for s in states]
    best: dict[str, np.ndarray] = {}
    # Interleave the controllers over several rounds and keep each one's best round, so a burst
    # of load from other processes on the shared cores does not land on one controller only.
    for _ in range(args.rounds):
        for label in labels:
            d = time_controller(label, states, refs, args.calls, args.warmup)
            if label not in best or np.median(d) < np.median(best[label]):
                best[label] = d
    pid50 = float(np.median(best["pid"]))
    for label in labels:
        d = best[label]
        p50 = float(np.median(d))
        print(json.dumps({
            "bench": "controller_step",
            "controller": label,
            "p50_us": round(p50, 2),
            "mean_us": round(float(np.mean(d)), 2),
            "p99_us": round(float(np.percentile(d, 99)), 2),
            "ratio_to_pid_p50": round(p50 / pid50, 3),
            "calls": int(args.calls),
            "python": platform.python_version(),
        }), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
