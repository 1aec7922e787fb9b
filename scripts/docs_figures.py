"""Draw the figures of the README and the docs again, from flights and runs the project makes.

Every figure comes from the project's own commands, so anyone can regenerate it:

* ``docs/figures/demo-flight.png`` (README, docs home): ``offboard-fxt demo`` flies the shipped
  helix over MAVLink on the bundled plant (case-1 disturbance); ``offboard-fxt plot`` draws its
  log; the tracking figure (3-D and per axis) is stacked over the error figure.
* ``docs/figures/demo-observer.png``, ``demo-commands.png``: the same flight's observer estimate
  and thrust commands.
* ``docs/figures/paper-case1-trajectory.png``, ``paper-case1-torque-roll.png``:
  ``offboard-fxt compare --case 1`` (the paper's study).
* ``docs/figures/real-px4-sih-commands.png``, ``real-arducopter-tracking.png``: ``offboard-fxt
  plot`` of the two logs flown on real autopilot SITLs (``docs/real-sitl``).

    python scripts/docs_figures.py                 # all (a one-minute flight, the comparison, the logs)
    python scripts/docs_figures.py --reuse runs/docs-demo     # redraw from a demo already flown
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "figures"
ENV = dict(os.environ, MPLBACKEND="Agg")


def _cli(*args: str) -> None:
    r = subprocess.run([sys.executable, "-m", "offboard_fxt.cli", *args], env=ENV, cwd=ROOT,
                       capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"offboard-fxt {' '.join(args)} failed ({r.returncode}):\n{r.stderr[-2000:]}")


def _stack(top: Path, bottom: Path, out: Path) -> None:
    """Two PNGs one over the other on white, the narrower centred."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    a, b = plt.imread(top)[..., :3], plt.imread(bottom)[..., :3]
    w = max(a.shape[1], b.shape[1])

    def pad(img):
        left = (w - img.shape[1]) // 2
        return np.pad(img, ((0, 0), (left, w - img.shape[1] - left), (0, 0)), constant_values=1.0)

    plt.imsave(out, np.concatenate([pad(a), pad(b)], axis=0))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reuse", default=None, help="a demo output directory to draw instead of flying")
    args = ap.parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        demo = Path(args.reuse) if args.reuse else ROOT / "runs" / "docs-demo"
        if not args.reuse:
            shutil.rmtree(demo, ignore_errors=True)
            _cli("demo", "--out", str(demo), "--quiet")
        _cli("plot", str(demo), "--out", str(tmp / "demo"))
        _stack(tmp / "demo" / "tracking.png", tmp / "demo" / "errors.png", OUT / "demo-flight.png")
        shutil.copy(tmp / "demo" / "observer.png", OUT / "demo-observer.png")
        shutil.copy(tmp / "demo" / "commands.png", OUT / "demo-commands.png")

        _cli("compare", "--case", "1", "--out", str(tmp / "c1"))
        shutil.copy(tmp / "c1" / "trajectory_3d.png", OUT / "paper-case1-trajectory.png")
        shutil.copy(tmp / "c1" / "torque_u2.png", OUT / "paper-case1-torque-roll.png")

        real = ROOT / "docs" / "real-sitl"
        _cli("plot", str(real / "px4-v1.16-sih_paper_helix_fxt.csv"), "--out", str(tmp / "px4"))
        shutil.copy(tmp / "px4" / "commands.png", OUT / "real-px4-sih-commands.png")
        _cli("plot", str(real / "arducopter-4.7dev_paper_helix_fxt.csv"), "--out", str(tmp / "apm"))
        shutil.copy(tmp / "apm" / "tracking.png", OUT / "real-arducopter-tracking.png")
    for f in sorted(OUT.glob("*.png")):
        print(f.relative_to(ROOT))
    return 0


if __name__ == "__main__":
    sys.exit(main())
