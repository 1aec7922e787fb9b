"""Wall time of the 20 s paper scenario (RK4 at 1 ms, position and attitude loops, one controller).

Prints one JSON line ``{"scenario", "sim_s", "wall_s", "realtime_factor"}``. The numba kernels are
compiled (or loaded from their cache) by a short warm-up run first, which is not timed; the
figure is the best of ``--repeat`` timed runs, so other load on the machine inflates it less.

Usage::

    python scripts/bench_sim.py                       # continuous mode, FxT, case 1
    python scripts/bench_sim.py --control-rate 250    # discrete mode (ZOH position loop)
"""

from __future__ import annotations

import argparse
import json
import time

from offboard_fxt.sim.paper import run_paper


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--controller", default="fxt")
    p.add_argument("--case", default="1", choices=("none", "1", "2"))
    p.add_argument("--duration", type=float, default=20.0, help="simulated time [s]")
    p.add_argument("--control-rate", type=float, default=None, metavar="HZ",
                   help="discrete mode at HZ (default: continuous)")
    p.add_argument("--repeat", type=int, default=3)
    a = p.parse_args()
    run_paper(a.controller, a.case, duration_s=0.1, control_rate_hz=a.control_rate)  # JIT warm-up
    best = float("inf")
    for _ in range(max(1, a.repeat)):
        t0 = time.perf_counter()
        run_paper(a.controller, a.case, duration_s=a.duration, control_rate_hz=a.control_rate)
        best = min(best, time.perf_counter() - t0)
    mode = "continuous" if a.control_rate is None else f"discrete {a.control_rate:g} Hz"
    print(json.dumps({
        "scenario": f"paper case {a.case}, {a.controller}, {mode}, RK4 dt=1 ms, both loops, "
                    f"after JIT warm-up, best of {max(1, a.repeat)}",
        "sim_s": a.duration,
        "wall_s": round(best, 4),
        "realtime_factor": round(a.duration / best, 2),
    }))


if __name__ == "__main__":
    main()
