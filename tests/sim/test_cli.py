"""``offboard-fxt sim`` and ``compare`` as a user runs them (subprocesses, files on disk)."""

import json
import os
import subprocess
import sys

import pytest

from offboard_fxt.sim.metrics import REQUIRED_KEYS

ENV = dict(os.environ, MPLBACKEND="Agg")


def _cli(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "offboard_fxt.cli", *args], capture_output=True,
                          text=True, env=ENV, timeout=timeout)


def test_sim_writes_the_log_metrics_and_figures(tmp_path):
    out = tmp_path / "fxt"
    r = _cli("sim", "--controller", "fxt", "--case", "1", "--duration", "2", "--out", str(out))
    assert r.returncode == 0, r.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert set(REQUIRED_KEYS) <= set(m)
    assert m["controller"] == "fxt" and m["mode"] == "continuous"
    # The run header echoes every parameter used.
    conf = json.loads((out / "run.json").read_text())["configuration"]
    assert conf["position_gains"]["delta"] == 0.05 and conf["attitude_gains"]["delta"] == 0.02
    assert conf["observer"]["tp_s"] == 2.0 and conf["limits"]["uz_min_factor"] == -0.8
    header = (out / "log.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "t_s" and "s_x" in header and "u1_n" in header
    assert len((out / "log.csv").read_text().splitlines()) == 2001
    for f in ("observer_position.png", "observer_attitude.png", "position_tracking.png",
              "attitude_tracking.png", "velocity_tracking.png", "virtual_controls.png",
              "torques.png", "trajectory_3d.png"):
        assert (out / f).stat().st_size > 10_000
    # The metrics table is printed on stdout.
    assert "RMSE_pos" in r.stdout and "fxt" in r.stdout


def test_compare_writes_one_metrics_object_keyed_by_controller_and_the_figures(tmp_path):
    out = tmp_path / "c2"
    r = _cli("compare", "--case", "2", "--duration", "3", "--control-rate", "250", "--out", str(out))
    assert r.returncode == 0, r.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert set(m) == {"fxt", "ft", "smc"}
    for v in m.values():
        assert set(REQUIRED_KEYS) <= set(v)
    for f in ("error_x.png", "error_y.png", "error_z.png", "torque_u2.png", "torque_u3.png",
              "torque_u4.png"):
        assert (out / f).stat().st_size > 10_000
    run = json.loads((out / "run.json").read_text())
    assert run["timing"] == "discrete" and run["control_rate_hz"] == 250.0


@pytest.mark.parametrize(
    "args,fragment",
    [
        (("sim", "--control-rate", "5000"), "expected a number 1 <= value <= 1000 [Hz]"),
        (("sim", "--controller", "pid"), "needs --control-rate"),
        (("sim", "--duration", "-1"), "expected a number 0.01 <= value <= 300 [s]"),
        (("sim", "--duration", "0.001"), "expected a number 0.01 <= value <= 300 [s]"),
        (("sim", "--duration", "1e9"), "expected a number 0.01 <= value <= 300 [s]"),
        (("sim", "--seed", "-1"), "expected an integer 0 <= value <= 4294967295"),
        (("compare", "--seed", "-1"), "expected an integer 0 <= value <= 4294967295"),
        (("compare", "--duration", "0.001"), "expected a number 0.01 <= value <= 300 [s]"),
    ],
)
def test_bad_input_is_one_line_and_exit_code_2(args, fragment, tmp_path, capsys):
    # In-process through the real dispatcher (the subprocess path is covered above).
    from offboard_fxt.cli import main

    try:
        code = main([*args, "--out", str(tmp_path / "x")])
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and fragment in err[0]


def test_bench_script_prints_one_json_line_with_the_four_fields():
    # Not a timing test: only the output format (the speed figure is measured by hand).
    from pathlib import Path

    script = Path(__file__).resolve().parents[2] / "scripts" / "bench_sim.py"
    r = subprocess.run([sys.executable, str(script), "--duration", "0.5", "--repeat", "1"],
                       capture_output=True, text=True, env=ENV, timeout=120)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert len(lines) == 1
    rec = json.loads(lines[0])
    assert set(rec) == {"scenario", "sim_s", "wall_s", "realtime_factor"}
    assert rec["sim_s"] == 0.5 and rec["wall_s"] > 0
