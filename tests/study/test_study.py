"""The study end to end on a tiny grid: the table's columns and units, the batched and the
single-flight path giving the same flights, resuming, maps and claims; and the layer rule that
only the flights layer imports the plant.

Flights are 3 s (300 ticks at 100 Hz): long enough for every metric to be computed (the spectrum
needs 8 s and is NaN, which the table must carry), short enough for the file to take tens of
seconds.
"""

from __future__ import annotations

import ast
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from offboard_fxt.errors import UserError
from offboard_fxt.flights.batch import fly_batch
from offboard_fxt.flights.single import fly_single
from offboard_fxt.study.grid import Flight, Plane, StudySpec, StudyVehicle, make_tasks, parse_plane
from offboard_fxt.study.metrics import COLUMNS, SETTLE_BAND_M, flight_metrics
from offboard_fxt.study.run import ID_UNITS, UNITS, run_study, write_table
from offboard_fxt.study.tuning import STUDY_CONTROLLERS, study_tuning

ROOT = Path(__file__).resolve().parents[2]
TINY = StudySpec(controllers=("fxt", "smc", "ft", "pid"),
                 planes=(Plane("lag_s", (0.02, 0.08), "disturbance", ("none", "case2")),),
                 seeds=(1,), duration_s=3.0, chunk=3)


@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    rows, n_new = run_study(TINY, out, workers=1)
    return out, rows, n_new


def test_tiny_study_table_has_every_flight_with_its_columns_and_units(tiny_study):
    import pyarrow.parquet as pq

    out, rows, n_new = tiny_study
    assert n_new == 8  # 4 controllers x 4 vehicles in chunks of 3 (2 per controller)
    assert len(rows) == 16
    paths = write_table(rows, out)
    table = pq.read_table(paths["parquet"])
    assert table.column_names == list(UNITS)
    assert {f.name: f.metadata[b"unit"].decode() for f in table.schema} == UNITS
    assert json.loads(paths["units"].read_text()) == UNITS
    # the units every metric column is documented with
    assert UNITS["rmse_m"] == "m" and UNITS["settle_s"] == "s" and UNITS["thrust_peak_db"] == "dB"
    assert UNITS["chatter_axis_rad_s"] == "rad/s" and UNITS["control_energy_m2_s4"] == "m^2/s^4"
    assert set(COLUMNS) | set(ID_UNITS) == set(UNITS)
    header = paths["csv"].read_text().splitlines()[0].split(",")
    assert header == list(UNITS)
    d = table.to_pydict()
    assert sorted(set(d["controller"])) == ["ft", "fxt", "pid", "smc"]
    assert set(d["path"]) == {"batched"}
    assert set(zip(d["lag_s"], d["disturbance"], strict=True)) == {
        (0.02, "none"), (0.02, "case2"), (0.08, "none"), (0.08, "case2")}
    # the paper's initial error, 0.87 m, is the flight's peak; the spectrum needs 8 s (NaN here)
    assert all(p == pytest.approx(math.sqrt(0.75), abs=1e-6) for p in d["peak_m"])
    assert all(v is None or math.isnan(v) for v in d["thrust_peak_db"])
    assert not any(d["diverged"])


def test_batched_and_single_paths_fly_the_same_flights():
    flights = [Flight("fxt", StudyVehicle(disturbance="case2"), seed=4, duration_s=3.0),
               Flight("ft-tanh", StudyVehicle(lag_s=0.1, noise_m_s=0.0), seed=5, duration_s=3.0),
               Flight("geometric-obs", StudyVehicle(delay_s=0.05, disturbance="wind"), seed=6, duration_s=3.0)]
    batch = fly_batch(flights)
    for f, b in zip(flights, batch, strict=True):
        s = fly_single(f)
        for key in ("t_s", "err_enu_m", "thrust_norm", "thrust_n", "q_sp_wxyz", "tilt_rad"):
            # the same kernels in the same order: equal to the last bit (1e-12 m would already
            # be a different flight's worth of rounding after 300 closed-loop ticks)
            assert np.array_equal(s[key], b[key]), (f.controller, key)
        ms = flight_metrics(s, mass_kg=s["mass_kg"], g_m_s2=s["g_m_s2"], hover_thrust=s["hover_thrust"])
        mb = flight_metrics(b, mass_kg=b["mass_kg"], g_m_s2=b["g_m_s2"], hover_thrust=b["hover_thrust"])
        assert json.dumps(ms) == json.dumps(mb)


def test_a_finished_study_resumes_without_flying_again(tiny_study):
    out, rows, _ = tiny_study
    again, n_new = run_study(TINY, out, workers=1)
    assert n_new == 0
    assert json.dumps(again) == json.dumps(rows)


def test_a_study_directory_refuses_other_settings(tiny_study):
    out, _, _ = tiny_study
    other = StudySpec(controllers=TINY.controllers, planes=TINY.planes, seeds=(1, 2), duration_s=3.0)
    with pytest.raises(UserError, match="other settings"):
        run_study(other, out, workers=1)


def test_maps_and_claims_are_written_from_the_table(tiny_study):
    from offboard_fxt.study.claims import write_claims
    from offboard_fxt.study.maps import MAP_METRICS, write_maps

    out, rows, _ = tiny_study
    paths = write_maps(rows, TINY, out, metrics=("rmse_tail_m", "settle_s"))
    assert [p.name for p in paths] == ["rmse_tail_m__lag_s__disturbance.png", "settle_s__lag_s__disturbance.png"]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in paths)
    assert set(MAP_METRICS) <= set(COLUMNS)
    files = write_claims(rows, TINY, out)
    claims = json.loads(files["claims_json"].read_text())
    assert [c["claim"] for c in claims] == ["faster settling", "less chattering",
                                            "less chattering (thrust)", "better rejection"]
    for c in claims:
        assert c["verdict"] == "held" or c["verdict"].startswith(("does not hold", "holds only when"))
    # rejection is judged on the disturbed vehicles only (case2 here: 2 of 4)
    assert claims[-1]["vehicles"] == 2
    assert "| faster settling |" in files["claims_md"].read_text()


def test_settling_and_divergence_follow_their_stated_thresholds():
    t = np.arange(300) * 0.01
    err = np.zeros((300, 3))
    err[:, 0] = np.where(t < 1.0, 0.5, 0.5 * SETTLE_BAND_M)
    log = {"t_s": t, "err_enu_m": err, "thrust_norm": np.full(300, 0.5), "thrust_n": np.full(300, 9.81),
           "axis_enu": np.tile([0.0, 0.0, 1.0], (300, 1)), "tilt_rad": np.zeros(300),
           "saturated": np.zeros(300, bool), "ground": np.zeros(300, bool)}
    m = flight_metrics(log, mass_kg=1.0, g_m_s2=9.81, hover_thrust=0.5)
    assert m["settle_s"] == pytest.approx(1.0)
    assert not m["diverged"] and m["chatter_thrust_1_s"] == 0.0 and m["control_energy_m2_s4"] == 0.0
    err[-1, 0] = 3.5
    m = flight_metrics(log, mass_kg=1.0, g_m_s2=9.81, hover_thrust=0.5)
    assert m["diverged"] and math.isnan(m["settle_s"])


def test_tuning_rule_places_one_bandwidth_for_every_sliding_mode_law():
    v = StudyVehicle(lag_s=0.05, att=1.0, delay_s=0.014)
    w = 0.55 / (0.175 + 0.05 + 0.014)
    for name in STUDY_CONTROLLERS:
        tn = study_tuning(name, v)
        assert tn.omega_rad_s == pytest.approx(w)
    smc = study_tuning("smc-tanh", v).gains
    assert smc.c == pytest.approx(w) and smc.q + smc.k / smc.eps == pytest.approx(w)
    geo = study_tuning("geometric", v).gains
    assert geo.kx_s2 == pytest.approx(w * w) and geo.kv_s == pytest.approx(2 * w)
    assert study_tuning("pid", StudyVehicle(tw=2.5)).gains.thr_hover == pytest.approx(0.4)


def test_grid_planes_share_the_nominal_vehicle_and_chunks_keep_one_controller():
    spec = StudySpec(controllers=("fxt", "pid"), planes=(
        parse_plane("lag_s=0.01,0.05:att=1,2"), parse_plane("tw=2.04,3:disturbance=case1,none")),
        seeds=(1, 2), chunk=3)
    assert len(spec.vehicles()) == 7  # 4 + 4, the nominal in both
    tasks = make_tasks(spec.flights(), spec.chunk)
    assert all(len({f.controller for f in t.flights}) == 1 for t in tasks)
    assert sum(len(t.flights) for t in tasks) == 2 * 7 * 2
    with pytest.raises(UserError, match="unknown axis"):
        parse_plane("mass=1,2:tw=2,3")
    with pytest.raises(UserError, match="lag_s must be in"):
        StudyVehicle(lag_s=0.5)


def test_only_the_flights_layer_and_the_cli_import_the_plant():
    flights = {"offboard_fxt/flights/mission.py", "offboard_fxt/flights/single.py",
               "offboard_fxt/flights/batch.py"}
    found = set()
    for path in (ROOT / "offboard_fxt").rglob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            if any(n.split(".")[0] == "sitl_plant" for n in names):
                found.add(path.relative_to(ROOT).as_posix())
    # the command-line modules may (the demo's options are the plant's); nothing else may
    assert flights <= found
    assert {p for p in found - flights if not p.endswith("/cli.py")} == set()


def test_study_cli_rejects_bad_options_in_one_line(tmp_path):
    r = subprocess.run([sys.executable, "-m", "offboard_fxt.cli", "study", "--controllers", "fxt,nope",
                        "--out", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines()[-1].startswith("offboard-fxt: ")
    assert "nope" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.campaign
def test_a_dask_scheduler_flies_the_study_as_this_process_does(tmp_path, tiny_study):
    distributed = pytest.importorskip("distributed")
    _, rows, _ = tiny_study
    small = StudySpec(controllers=("fxt",), planes=TINY.planes, seeds=(1,), duration_s=3.0, chunk=3)
    # GIVEN a local Dask cluster (threads, one worker) WHEN the study is submitted to it
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        remote, n_new = run_study(small, tmp_path / "dask", scheduler=cluster.scheduler_address)
    # THEN every chunk came back with the rows this process flew for the same flights
    assert n_new == 2
    assert json.dumps(remote) == json.dumps([r for r in rows if r["controller"] == "fxt"])
