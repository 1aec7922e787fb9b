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
    # The metrics table is printed on stdout; the 2 s run says why its late metrics are blank
    assert "RMSE_pos" in r.stdout and "fxt" in r.stdout
    assert "count t >= 5 s only" in " ".join(r.stderr.split()) and m["rmse_pos_m"] is None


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
    from offboard_fxt.sim.figures import COMPARE_FIGURES

    # the names a rerun clears are exactly the ones compare writes
    assert sorted(p.name for p in out.glob("*.png")) == sorted(COMPARE_FIGURES)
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
        # a rate the chosen timing would not use is refused (before: ignored, continuous flown)
        (("compare", "--timing", "continuous", "--control-rate", "100"),
         "--control-rate 100: not used with --timing continuous"),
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


def test_a_rerun_into_the_same_folder_leaves_no_figure_of_the_earlier_run_and_other_runs_are_refused(tmp_path):
    """GIVEN a folder an earlier sim wrote (log, metrics, figures) WHEN sim runs there again with
    --no-figures THEN none of the earlier figures is left beside the new metrics (before: the
    old PNGs stayed, showing another run); a folder holding another kind of run (a campaign's
    runs.csv) is refused in one line and left as it was."""
    from offboard_fxt.sim.figures import RUN_FIGURES

    out = tmp_path / "run"
    assert _cli("sim", "--duration", "1", "--out", str(out)).returncode == 0
    assert sorted(p.name for p in out.glob("*.png")) == sorted(RUN_FIGURES)
    r = _cli("sim", "--duration", "1", "--case", "1", "--no-figures", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.iterdir()) == ["log.csv", "metrics.json", "run.json"]
    assert json.loads((out / "metrics.json").read_text())["case"] == "1"
    other = tmp_path / "campaign"
    other.mkdir()
    (other / "runs.csv").write_text("x\n")
    r = _cli("compare", "--case", "1", "--out", str(other))
    assert r.returncode == 2 and "holds files of another kind of run (runs.csv)" in r.stderr
    assert [p.name for p in other.iterdir()] == ["runs.csv"]
    # a picture that is not one of the commands' own is not deleted: the folder is refused
    pics = tmp_path / "pictures"
    pics.mkdir()
    (pics / "mine.png").write_bytes(b"png")
    r = _cli("sim", "--duration", "1", "--out", str(pics))
    assert r.returncode == 2 and "(mine.png)" in r.stderr and (pics / "mine.png").read_bytes() == b"png"
