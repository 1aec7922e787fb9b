#!/usr/bin/env python3
"""Start-up cost of the numba kernels: wall time of importing the controllers and the simulator,
the first FxT update (observer + position loop) and a first 0.1 s closed-loop simulation.

Run it three ways to compare (one JSON line each)::

    NUMBA_CACHE_DIR=$(mktemp -d) python scripts/bench_jit_start.py   # cold: everything compiles
    NUMBA_CACHE_DIR=<same dir>   python scripts/bench_jit_start.py   # warm: loaded from the cache
    NUMBA_DISABLE_JIT=1          python scripts/bench_jit_start.py   # plain Python
"""

from __future__ import annotations

import json
import os
import time

t0 = time.perf_counter()
from offboard_fxt.sim.campaign import build_controller  # noqa: E402
from offboard_fxt.sim.closed_loop import run_closed_loop  # noqa: E402
from offboard_fxt.sim.scenario import PAPER_REFERENCE  # noqa: E402
from offboard_fxt.types import VehicleState  # noqa: E402

t_import = time.perf_counter() - t0


def main() -> int:
    import numpy as np

    ctrl = build_controller("fxt", mass_kg=2.0, g_m_s2=9.8)
    ref = PAPER_REFERENCE(0.0)
    state = VehicleState(0.0, ref.pos_enu_m + 0.5, np.zeros(3))
    t1 = time.perf_counter()
    ctrl.reset(state, ref)
    ctrl.update(0.004, state, PAPER_REFERENCE(0.004))
    t_update = time.perf_counter() - t1
    t2 = time.perf_counter()
    run_closed_loop(build_controller("fxt", mass_kg=2.0, g_m_s2=9.8), PAPER_REFERENCE, 0.1)
    t_sim = time.perf_counter() - t2
    print(json.dumps({
        "bench": "jit_start",
        "jit": os.environ.get("NUMBA_DISABLE_JIT", "0") != "1",
        "import_s": round(t_import, 3),
        "first_update_s": round(t_update, 3),
        "first_sim_0p1s_s": round(t_sim, 3),
        "total_s": round(t_import + t_update + t_sim, 3),
    }), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
