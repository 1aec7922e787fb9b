"""Monte Carlo campaigns: seeds shared by controllers, resumability, summaries, latency, local
process pool, Dask (against a LocalCluster started here) and the CLI as a subprocess.

Runs are short (2-3 s of simulated time) so the whole file stays within a few tens of seconds;
the real 100-run campaign is marked ``campaign``.
"""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from offboard_fxt.control.factory import make_position_controller
from offboard_fxt.errors import UserError
from offboard_fxt.sim.campaign import (
    IC_SPREAD_RANGE_M,
    SUMMARY_METRICS,
    CampaignSpec,
    RunStore,
    StateDelay,
    _stats,
    execute,
    ic_spread_magnitudes,
    make_tasks,
    run_campaign,
    run_one,
)
from offboard_fxt.sim.closed_loop import run_closed_loop
from offboard_fxt.types import Reference, VehicleState

SHORT = CampaignSpec(case="2", duration_s=2.0)


def test_every_controller_flies_the_same_seed_and_initial_error():
    # GIVEN a campaign of three controllers and four runs
    tasks = make_tasks(["fxt", "pid", "geometric"], 4, SHORT)
    # THEN each run index has one seed and one initial error, shared by all controllers
    by_index: dict[int, set] = {}
    for t in tasks:
        by_index.setdefault(t.index, set()).add((t.seed, t.ic_error_enu_m))
    assert len(tasks) == 12
    assert all(len(v) == 1 for v in by_index.values())
    # AND run i uses seed 1 + i, and different runs have different initial errors
    assert sorted(next(iter(v))[0] for v in by_index.values()) == [1, 2, 3, 4]
    assert len({next(iter(v))[1] for v in by_index.values()}) == 4
    # AND the initial errors lie in the +-0.5 m cube
    assert all(max(abs(c) for c in t.ic_error_enu_m) <= 0.5 for t in tasks)


def test_ic_spread_spans_four_decades_with_exact_magnitudes():
    mags = ic_spread_magnitudes(5)
    assert mags == pytest.approx([0.01, 0.1, 1.0, 10.0, 100.0], rel=1e-12)
    assert IC_SPREAD_RANGE_M[1] / IC_SPREAD_RANGE_M[0] == pytest.approx(1e4)
    tasks = make_tasks(["fxt"], 3, CampaignSpec(ic_spread=5, duration_s=2.0))
    for t in tasks:
        assert np.linalg.norm(t.ic_error_enu_m) == pytest.approx(mags[t.level], rel=1e-12)


def test_state_delay_feeds_the_controller_the_old_state():
    # GIVEN a PID controller behind a 10 ms delay, fed states 4 ms apart moving 1 m per tick
    inner = make_position_controller("pid", mass_kg=2.0, g_m_s2=9.8)
    c = StateDelay(inner, 0.010)
    ref = Reference(0.0, np.zeros(3))
    c.reset(VehicleState(0.0, np.zeros(3), np.zeros(3)), ref)
    seen = []
    for k in range(1, 8):
        t = 0.004 * k
        c.update(t, VehicleState(t, [float(k), 0.0, 0.0], np.zeros(3)), ref)
        seen.append(c.diagnostics.err_pos_enu_m[0])
    # THEN at t = 4k ms it saw the newest state at least 10 ms old: tick k - 3 (12 ms), or the
    # initial state before that existed (delay rounded up to whole 4 ms ticks)
    assert seen == [0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0]
    assert c.name == "pid"


def test_latency_degrades_tracking_in_closed_loop():
    # GIVEN FxT on the paper scenario for 3 s, without and with 60 ms of state delay
    def rmse(latency_s):
        ctrl = make_position_controller("fxt", mass_kg=2.0, g_m_s2=9.8)
        if latency_s:
            ctrl = StateDelay(ctrl, latency_s)
        r = run_closed_loop(ctrl, None, 3.0)
        e = np.linalg.norm(r.err_pos, axis=1)
        return float(np.sqrt(np.mean(e[r.t >= 2.0] ** 2)))

    # THEN the delayed loop tracks worse: 60 ms is about half the 130 ms time constant of
    # FxT's local linear gain (7.7 1/s), so the residual error grows markedly (measured: x2.2);
    # we claim only "> 1.5x", well clear of run-to-run float noise (the runs are deterministic)
    base, late = rmse(0.0), rmse(0.060)
    assert late > 1.5 * base


def test_thrust_ceiling_reaches_every_guarded_controller_exactly():
    # GIVEN a campaign thrust ceiling of 25 N and a 10 m error straight below the setpoint
    from offboard_fxt.sim.campaign import build_controller

    state = VehicleState(0.0, [0.0, 0.0, -10.0], np.zeros(3))
    ref = Reference(0.0, np.zeros(3))
    for label in ("fxt", "smc", "geometric"):
        c = build_controller(label, mass_kg=2.0, g_m_s2=9.8, thrust_max_n=25.0)
        c.reset(state, ref)
        # THEN the commanded thrust is exactly the ceiling
        assert c.update(0.0, state, ref).thrust_n == pytest.approx(25.0, abs=1e-9), label
    with pytest.raises(UserError, match="--thrust-max"):
        CampaignSpec(thrust_max_n=-1.0)


def test_run_one_returns_the_section_14_metrics_and_run_info():
    task = make_tasks(["fxt"], 1, SHORT)[0]
    row = run_one(task)
    for key in ("settle_time_pos_s", "rmse_pos_m", "chatter_index", "max_abs_torque",
                "energy_torque", "fixed_time_bound_s", "e0_norm_m", "wall_s", "diverged"):
        assert key in row
    # the FxT row carries its ideal Theorem-6 position bound (6.16 s with the defaults)
    assert row["fixed_time_bound_s"] == pytest.approx(6.16, abs=0.01)
    assert row["diverged"] is False
    json.dumps(row)  # every value is JSON-serialisable (no NaN/inf: None instead)


def test_campaign_writes_outputs_and_resumes_without_rerunning(tmp_path):
    # GIVEN a small campaign run in this process
    out = tmp_path / "mc"
    res = run_campaign(["fxt", "pid"], 2, SHORT, out, workers=1)
    for name in ("campaign.json", "runs.csv", "summary.json", "summary.md", "boxplots.png",
                 "settling_cdf.png"):
        assert (out / name).is_file(), name
    rows = list(csv.DictReader(open(out / "runs.csv")))
    assert len(rows) == 4
    # THEN the summary's median is the median of the rows (IAE: defined for 2 s runs, unlike the
    # after-5-s RMSE)
    iae = sorted(float(r["iae_pos"]) for r in rows if r["controller"] == "pid")
    assert res.summary["pid"]["iae_pos"]["median"] == pytest.approx(np.median(iae), rel=1e-12)
    assert res.summary["pid"]["iae_pos"]["worst"] == pytest.approx(max(iae), rel=1e-12)
    # WHEN it is restarted with one more run
    stamps = {p: p.stat().st_mtime_ns for p in (out / "runs").rglob("*.json")}
    store = RunStore(out)
    tasks = make_tasks(["fxt", "pid"], 3, SHORT)
    n_new = execute(tasks, store, workers=1)
    # THEN only the two new runs were simulated, the finished ones were left untouched
    assert n_new == 2
    assert all(p.stat().st_mtime_ns == s for p, s in stamps.items())
    assert execute(tasks, store, workers=1) == 0


def test_restart_with_other_settings_is_refused(tmp_path):
    run_campaign(["pid"], 1, SHORT, tmp_path, workers=1, figures=False)
    with pytest.raises(UserError, match=r"other settings: case='2' \(now 'none'\)"):
        run_campaign(["pid"], 1, CampaignSpec(case="none", duration_s=2.0), tmp_path, workers=1)


def test_a_folder_holding_another_kind_of_run_is_refused_and_left_as_it_was(tmp_path):
    """GIVEN a folder a compare wrote (its metrics, no campaign.json) or one whose campaign.json
    is another command's (a study's) WHEN a campaign is pointed at it THEN it is refused naming
    what is there (before: the campaign wrote into the compare folder; the study's settings
    read as a campaign's with every field None) and nothing is written."""
    other = tmp_path / "compare"
    other.mkdir()
    (other / "metrics.json").write_text("{}")
    with pytest.raises(UserError, match=r"holds files that are not a campaign's \(metrics\.json\)"):
        run_campaign(["pid"], 1, SHORT, other, workers=1, figures=False)
    assert [p.name for p in other.iterdir()] == ["metrics.json"]
    study = tmp_path / "study"
    study.mkdir()
    (study / "campaign.json").write_text(json.dumps({"preset": "tiny", "planes": [1]}))
    with pytest.raises(UserError, match=r"holds another kind of run \(its campaign\.json has other fields\)"):
        run_campaign(["pid"], 1, SHORT, study, workers=1, figures=False)
    assert [p.name for p in study.iterdir()] == ["campaign.json"]


def test_unknown_controller_is_a_user_error(tmp_path):
    with pytest.raises(UserError, match="unknown controller 'lqr'"):
        run_campaign(["fxt", "lqr"], 1, SHORT, tmp_path)


def test_process_pool_gives_the_same_results_as_one_process(tmp_path):
    # GIVEN the same tasks run in this process and in a pool of 2 worker processes
    tasks = make_tasks(["smc", "geometric"], 2, SHORT)
    a, b = RunStore(tmp_path / "a"), RunStore(tmp_path / "b")
    execute(tasks, a, workers=1)
    execute(tasks, b, workers=2)
    # THEN every metric is bit-identical (the simulation is deterministic given the seed)
    for t in tasks:
        ra, rb = a.load(t), b.load(t)
        ra.pop("wall_s"), rb.pop("wall_s")
        assert ra == rb


def test_dask_scheduler_runs_the_campaign(tmp_path):
    distributed = pytest.importorskip("distributed")
    # GIVEN a local Dask cluster (threads, one worker) started for this test
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        tasks = make_tasks(["fxt", "pid"], 2, SHORT)
        store = RunStore(tmp_path / "dask")
        # WHEN the campaign is submitted to its scheduler
        n = execute(tasks, store, scheduler=cluster.scheduler_address)
    # THEN every run came back and matches the same run simulated locally
    assert n == 4 and all(store.done(t) for t in tasks)
    local = run_one(tasks[0])
    remote = store.load(tasks[0])
    local.pop("wall_s"), remote.pop("wall_s")
    assert json.loads(json.dumps(local)) == remote


def test_unreachable_scheduler_is_a_one_line_user_error(tmp_path):
    tasks = make_tasks(["pid"], 1, SHORT)
    with pytest.raises(UserError, match="cannot reach Dask scheduler"):
        execute(tasks, RunStore(tmp_path), scheduler="tcp://127.0.0.1:9", connect_timeout_s=1.0)


def test_stats_count_unsettled_runs_as_worst():
    # GIVEN 10 runs of which 2 never settled
    vals = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, None, None]
    s = _stats(vals)
    # THEN the median is over all 10 with the unsettled sorted last ((5 + 6)/2 = 5.5 s), p90
    # and worst fall among the unsettled runs
    assert s["median"] == pytest.approx(5.5)
    assert s["p90"] is None and s["worst"] is None
    assert (s["n"], s["n_missing"]) == (10, 2)
    assert _stats([2.0, 1.0])["worst"] == 2.0


def test_summary_covers_every_metric():
    res_keys = set(SUMMARY_METRICS)
    assert {"settle_time_pos_s", "rmse_pos_m", "peak_pos_m", "chatter_index"} <= res_keys


@pytest.mark.network
def test_cli_campaign_subprocess_prints_table_and_writes_files(tmp_path):
    out = tmp_path / "cli"
    env = dict(os.environ, MPLBACKEND="Agg", COLUMNS="160")
    cmd = [sys.executable, "-m", "offboard_fxt.cli", "campaign", "--controllers", "fxt,geometric-obs",
           "--runs", "1", "--duration", "2", "--workers", "1", "--out", str(out)]
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=240)
    assert p.returncode == 0, p.stderr
    assert "geometric-obs" in p.stdout and "median" in p.stdout
    assert (out / "summary.md").is_file() and (out / "settling_cdf.png").is_file()
    md = (out / "summary.md").read_text()
    assert "offboard-fxt campaign --controllers fxt,geometric-obs" in md
    # AND a bad flag value is one line on stderr with exit code 2
    bad = subprocess.run(cmd[:5] + ["nope"] + cmd[6:], capture_output=True, text=True, env=env,
                         timeout=120)
    assert bad.returncode == 2
    assert bad.stderr.strip().count("\n") == 0 and "unknown controller 'nope'" in bad.stderr


@pytest.mark.campaign
def test_full_case2_campaign_100_runs(tmp_path):
    # The campaign: 5 controllers x 100 seeds of case 2 (about 10 minutes on 2 cores).
    out = Path(os.environ.get("OFFBOARD_FXT_CAMPAIGN_DIR", tmp_path / "mc"))
    res = run_campaign(["fxt", "ft", "smc", "pid", "geometric"], 100, CampaignSpec(case="2"), out)
    for c in res.controllers:
        assert res.summary[c]["diverged"]["count"] == 0, c
    # FxT settles every run within the 20 s, below its ideal bound (6.16 s) in the median
    fxt = res.summary["fxt"]["settle_time_pos_s"]
    assert fxt["n_missing"] == 0 and fxt["median"] < res.fixed_time_bound_s
    assert math.isfinite(fxt["worst"])


def test_a_settling_time_in_the_last_second_is_never_settled():
    """The dwell rule, exactly: a run settled at t counts only if it then stayed in the band for
    SETTLE_MIN_DWELL_S = 1 s before the end."""
    from offboard_fxt.sim.campaign import SETTLE_MIN_DWELL_S, settled_or_never

    assert SETTLE_MIN_DWELL_S == 1.0
    assert settled_or_never(19.956, 20.0) is None
    assert settled_or_never(19.0, 20.0) == 19.0
    assert settled_or_never(0.8, 20.0) == 0.8
    assert settled_or_never(None, 20.0) is None and settled_or_never(math.nan, 20.0) is None


def test_geometric_run_that_touches_the_band_at_the_end_is_reported_never(tmp_path):
    """GIVEN the geometric controller (no observer) on case 2, seed 2, 20 s at 250 Hz: its 4 cm
    oscillation dips inside the 2 cm band only in the last 44 ms (measured: settle 19.956 s)
    THEN its row has no settling time and the summary says ``never`` (before: 19.956 s, so a
    median over such runs read "20 s" for a controller that never settles)."""
    spec = CampaignSpec(case="2", duration_s=20.0, seed=2)
    row = run_one(make_tasks(["geometric"], 1, spec)[0])
    assert row["settle_time_pos_s"] is None
    out = tmp_path / "mc"
    res = run_campaign(["geometric"], 1, spec, out, workers=1, figures=False)
    assert res.summary["geometric"]["settle_time_pos_s"]["median"] is None
    md = (out / "summary.md").read_text()
    assert "| geometric | never / never / never |" in md
