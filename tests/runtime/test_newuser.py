"""The scripted new-user run: a clean clone, the README's commands, the commands of the new-user
report, bad inputs, and Ctrl-C typed into a real terminal.

Every command runs as ``python -m offboard_fxt.cli ...`` with the clean clone as the working
directory, so it is the clone's own code (``-m`` puts the working directory first on the path,
as ``pip install .`` in the clone would install it) and the README's relative paths
(``missions/...``) are what a user has. (Outside a git checkout the files a user needs are
copied instead, and the installed package runs.) Flights use a plant speed-up and the
shortest mission (``tests/runtime/missions/hop.yaml``: 0.6 m hop) to stay around a minute; the
README's own mission is checked, not flown, here (the demo tests fly it elsewhere).
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

from offboard_fxt.runtime.plant_process import PlantProcess, free_port

from .test_interrupts import PtyRun, processes_tagged

pytestmark = [pytest.mark.newuser, pytest.mark.network, pytest.mark.timeout(300)]

REPO = Path(__file__).resolve().parents[2]
HOP = "tests/runtime/missions/hop.yaml"
SPEED = "4"


def _strict_json(text: str):
    def refuse(name):
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=refuse)


@pytest.fixture(scope="module")
def clone(tmp_path_factory) -> Path:
    """A clean clone of this repository (committed files only); a copy of the files a user
    needs when the tree is not a git checkout (an unpacked sdist)."""
    dest = tmp_path_factory.mktemp("newuser") / "offboard-fxt"
    git = shutil.which("git")
    r = (subprocess.run([git, "clone", "-q", "--depth", "1", f"file://{REPO}", str(dest)],
                        capture_output=True, text=True, timeout=60) if git else None)
    if r is None or r.returncode != 0:
        dest.mkdir(parents=True, exist_ok=True)
        shutil.copy(REPO / "README.md", dest)
        shutil.copytree(REPO / "docs", dest / "docs")
        shutil.copytree(REPO / "missions", dest / "missions")
        shutil.copytree(REPO / "tests" / "runtime" / "missions", dest / "tests" / "runtime" / "missions")
    return dest


def _env(**extra) -> dict:
    return dict(os.environ, MPLBACKEND="Agg", COLUMNS="160", **extra)


def run(cwd: Path, *argv, timeout=120) -> subprocess.CompletedProcess:
    """``offboard-fxt ARGS`` as the user types it, in ``cwd``."""
    return subprocess.run([sys.executable, "-m", "offboard_fxt.cli", *argv], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env=_env())


def test_readme_commands_work_as_written(clone):
    """GIVEN the clone's README and the docs it links to (getting started, your own vehicle)
    THEN their quick-start and flying commands are there as the user reads them, and they work:
    ``offboard-fxt demo`` (here at x4 on the hop) exits 0 with OK, a plain CSV log every reader
    gets every column of, strict-JSON summary and sidecar, and the figures; ``sitl-plant`` then
    ``offboard-fxt fly udpin://... --mission ...`` flies and exits 0; ``plot`` draws the log."""
    readme = (clone / "README.md").read_text()
    assert "pip install . && offboard-fxt demo" in readme
    assert "(docs/getting-started.md)" in readme and "(docs/own-vehicle.md)" in readme
    started = (clone / "docs" / "getting-started.md").read_text()
    own = (clone / "docs" / "own-vehicle.md").read_text()
    for cmd in ("pip install . && offboard-fxt demo",
                "offboard-fxt fly udpin://0.0.0.0:14540 --mission missions/paper_helix.yaml",
                "sitl-plant --speed 1 &"):
        assert cmd in started, cmd
    assert own.startswith("# Flying your own vehicle") and "--hover-thrust" in own
    r = run(clone, "demo", "--speed", SPEED, "--mission", HOP, "--out", "runs/demo", "--quiet")
    assert r.returncode == 0, r.stderr[-3000:]
    assert "OK" in r.stdout and "log: runs/demo/flight.csv" in r.stdout
    out = clone / "runs" / "demo"
    summary = _strict_json((out / "summary.json").read_text())
    assert summary["result"] == "ok" and summary["final_phase"] == "done"
    meta = _strict_json((out / "flight.meta.json").read_text())
    with (out / "flight.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert rows and list(rows[0]) == meta["columns"]
    assert len(list((out / "figures").glob("*.png"))) == 7
    # the README's fly command, against the plant it says to start (free ports, x4, the hop)
    port, plant_port = free_port(), free_port()
    with PlantProcess(f"udp:{plant_port}:127.0.0.1:{port}", ["--speed", SPEED, "--quiet"],
                      log_file=clone / "runs" / "plant.log"):
        r = run(clone, "fly", f"udpin://127.0.0.1:{port}", "--mission", HOP, "--log", "runs/fly", "--quiet")
    assert r.returncode == 0, r.stderr[-3000:]
    assert _strict_json((clone / "runs" / "fly" / "summary.json").read_text())["ok"] is True
    r = run(clone, "plot", "runs/fly", "--out", "runs/fly-fig")
    assert r.returncode == 0 and len(r.stdout.split()) == 7, r.stderr


def test_missions_a_new_user_imports_and_checks(clone, tmp_path):
    """GIVEN the shipped QGroundControl plan
    WHEN converted and checked as the README says
    THEN the import names the x500, has a geofence and bounded waypoints; the check prints the
    lowest point, each waypoint path's deviation and the fields that matter on ArduPilot."""
    r = run(clone, "mission", "convert", "missions/survey_box.plan", "-o", str(tmp_path / "survey.yaml"))
    assert r.returncode == 0, r.stderr
    text = (tmp_path / "survey.yaml").read_text()
    assert "airframe: x500" in text and "geofence:" in text and "max_deviation_m: 0.5" in text
    r = run(clone, "mission", "check", str(tmp_path / "survey.yaml"), "--autopilot", "ardupilot")
    assert r.returncode == 0, r.stderr
    for frag in ("lowest point: z = 0.00 m", "largest deviation from the straight lines",
                 "fields that matter on ardupilot", "MOT_THST_HOVER"):
        assert frag in r.stdout, frag


@pytest.mark.parametrize("argv, rc, says", [
    (["fly", "udpin://127.0.0.1:1"], 2, "the following arguments are required: --mission"),
    (["fly", "quic://1.2.3.4:5", "--mission", HOP], 2, "unknown scheme"),
    (["demo", "--outage", "abc"], 2, "--outage 'abc': expected START:DURATION"),
    (["demo", "--disturbance", "case3"], 2, "--disturbance 'case3'"),
    (["demo", "--loss", "1.5"], 2, "probability"),
    (["mission", "convert", "missions/survey_box.plan", "-o", "x.yaml", "--airframe", "nope"], 2,
     "expected a bundled vehicle name (x500, sih_quadx, sih_quadx_ekf2, arducopter_quad)"),
    (["demo", "--airframe", "x5000"], 2, "found 'x5000' (no file x5000; did you mean x500?)"),
])
def test_bad_inputs_are_one_line_at_once(clone, argv, rc, says):
    """GIVEN a bad input a new user may type THEN one clear line, the exit code, no traceback,
    no run folder left behind, within seconds."""
    t0 = time.monotonic()
    r = run(clone, *argv, timeout=60)
    assert r.returncode == rc, r.stderr
    assert says in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert [ln for ln in r.stderr.splitlines() if "error" in ln] == [r.stderr.strip().splitlines()[-1]]
    assert not list((clone / "runs").glob("demo-*")) if (clone / "runs").exists() else True
    assert time.monotonic() - t0 < 15


def test_a_path_into_the_ground_is_refused(clone, tmp_path):
    """GIVEN a mission without a geofence with a goto to z = -3 m THEN ``mission check`` exits 2."""
    m = tmp_path / "low.yaml"
    m.write_text("name: low\nvehicle: {airframe: x500}\nsegments:\n  - {type: takeoff, height_m: 1.0}\n"
                 "  - {type: goto, point_m: [1, 0, -3], speed_m_s: 0.5}\n  - {type: land}\n")
    r = run(clone, "mission", "check", str(m))
    assert r.returncode == 2 and "goes below the take-off ground" in r.stderr, r.stderr


def test_help_pages_read_cleanly(clone):
    """GIVEN the --help pages a new user opens THEN no documentation markup, descriptions for
    fly, demo, identify and sitl-plant, every option of identify and sitl-plant explained, and
    sim accepts the campaign's geometric-obs."""
    for argv in ([], ["fly"], ["demo"], ["mission", "check"], ["identify"]):
        r = run(clone, *argv, "--help")
        assert r.returncode == 0 and "``" not in r.stdout, argv
    assert "Fly a mission on a PX4 or ArduPilot vehicle" in " ".join(run(clone, "fly", "--help").stdout.split())
    ident = " ".join(run(clone, "identify", "--help").stdout.split())
    assert "write the vehicle section a mission needs" in ident
    assert "--backend {pymavlink,mavsdk} MAVLink client library" in ident
    plant = subprocess.run([sys.executable, "-m", "sitl_plant.cli", "--help"], cwd=clone,
                           capture_output=True, text=True, timeout=60, env=_env())
    assert plant.returncode == 0 and "``" not in plant.stdout
    assert "--autopilot {px4,ardupilot} the autopilot it answers as" in " ".join(plant.stdout.split())
    assert "geometric-obs" in run(clone, "sim", "--help").stdout


def test_ctrl_c_typed_into_the_terminal_during_the_demo(clone):
    """GIVEN ``offboard-fxt demo`` in a real terminal (pty) in the clone
    WHEN the user types Ctrl-C in the hover
    THEN the plant (own process group) keeps flying, the runtime lands it, the run reports
    INTERRUPTED with exit code 130, and no plant process is left."""
    tag = uuid.uuid4().hex
    p = PtyRun([sys.executable, "-m", "offboard_fxt.cli", "demo", "--speed", "3", "--mission", HOP,
                "--out", "runs/ctrl-c"], _env(OFFBOARD_TEST_TAG=tag), cwd=clone)
    try:
        assert p.read_until(lambda t: "tracking " in t, 90), p.text[-3000:]
        p.type(b"\x03")
        rc = p.wait(60)
    finally:
        if p.returncode is None:
            p.kill()
    assert rc == 130, p.text[-3000:]
    assert "INTERRUPTED (SIGINT): landed and disarmed" in " ".join(p.text.split())
    s = _strict_json((clone / "runs" / "ctrl-c" / "summary.json").read_text())
    assert s["result"] == "interrupted"
    assert processes_tagged(tag) == []
