"""Bad input to every command is refused at once: exit code 2, one line on stderr naming the cause
(the file, field or option the user wrote), no traceback, nothing written anywhere and no run
folder left behind.

Every command runs in this process through its real entry point (``offboard_fxt.cli.main``,
``sitl_plant.cli.main``) with the working directory in a fresh folder, so any run folder or
stray file it wrote would show in that folder's snapshot; the input files live in another
folder whose snapshot must not change either. The table below holds the cases of the
reliability review, each named; the generated part draws out-of-range values for every numeric
option of every command (from the option's own bounds) and random files for every file argument.
A few cases run as real subprocesses (the YAML alias bomb, whose refusal must come at once).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from offboard_fxt import cliargs
from offboard_fxt.cli import build_parser
from offboard_fxt.cli import main as fxt_main
from offboard_fxt.runtime.flightlog import FlightLog
from offboard_fxt.sim.campaign import CampaignSpec
from sitl_plant.cli import build_parser as plant_parser
from sitl_plant.cli import main as plant_main

REPO = Path(__file__).resolve().parents[1]
MISSIONS = REPO / "missions"

# an alias bomb of 324 bytes standing for 9**9 (387 million) strings
BOMB = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{n}: &{n} [{', '.join([f'*{p}'] * 9)}]\n" for p, n in zip("abcdefgh", "bcdefghi", strict=True))


# --------------------------------------------------------------------------- fixtures


def _plan(hover_speed, items=None) -> str:
    """A QGroundControl plan: take off, one waypoint 20 m north, land (no ignored items, so a
    refusal is the only line)."""
    items = items or [(22, [0, 0, 0, None, 47.0, 8.0, 3.0]), (16, [0, 0, 0, None, 47.00018, 8.0, 3.0]),
                      (21, [0, 0, 0, None, 0, 0, 0])]
    mission = {"version": 2, "plannedHomePosition": [47.0, 8.0, 400.0],
               "items": [{"type": "SimpleItem", "command": c, "frame": 3, "params": p,
                          "autoContinue": True, "doJumpId": i + 1} for i, (c, p) in enumerate(items)]}
    if hover_speed is not None:
        mission["hoverSpeed"] = hover_speed
    return json.dumps({"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
                       "mission": mission})


def _mission_with(**changes) -> str:
    doc = yaml.safe_load((MISSIONS / "paper_helix.yaml").read_text())
    for path, value in changes.items():
        *head, last = path.split("__")
        sec = doc
        for h in head:
            sec = sec.setdefault(h, {})
        sec[last] = value
    return yaml.safe_dump(doc, sort_keys=False)


def _hover_log(directory: Path, rows: int) -> Path:
    """A flight log written by the runtime's own FlightLog (``rows`` = 0: the header only)."""
    log = FlightLog(directory, {"mission": "hover", "autopilot": "px4", "vehicle": {"mass_kg": 2.0}})
    for i in range(rows):
        log.row({"t_s": 10.0 + i / 30.0, "phase": "tracking", "segment": "1:hold", "z_m": 1.5,
                 "vz_m_s": 0.0, "thrust_norm": 0.6, "roll_rad": 0.0, "pitch_rad": 0.0,
                 "roll_cmd_rad": 0.0, "pitch_cmd_rad": 0.0})
    log.close()
    return directory


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> Path:
    """The input files of the table (read only by the commands)."""
    d = tmp_path_factory.mktemp("inputs")
    shutil.copy(MISSIONS / "paper_helix.yaml", d / "paper_helix.yaml")
    (d / "plan.plan").write_text(_plan(2.0))
    for name, hs in (("hs_zero", 0), ("hs_negative", -1), ("hs_nan", float("nan"))):
        (d / f"{name}.plan").write_text(_plan(hs))
    (d / "bomb.yaml").write_text(BOMB)
    (d / "binary.yaml").write_bytes(bytes(range(256)) * 8)
    (d / "big.yaml").write_text("# " + "x" * 5_000_000 + "\n")
    (d / "vehicle_no_hover.yaml").write_text("vehicle: {mass_kg: 2.0}\n")
    (d / "vehicle_names_airframe.yaml").write_text(
        "vehicle: {airframe: x500, mass_kg: 2.0, hover_thrust: 0.6}\n")
    (d / "vehicle_heavy.yaml").write_text("vehicle: {mass_kg: 1000000.0, hover_thrust: 0.6}\n")
    (d / "vehicle_weak.yaml").write_text("vehicle: {mass_kg: 2.0, hover_thrust: 0.6, thrust_max_n: 30}\n")
    (d / "airframe_partial.yaml").write_text("mass_kg: 2.0\nhover_thrust: 0.6\n")
    (d / "mission_names_mission.yaml").write_text(_mission_with(vehicle={"file": "paper_helix.yaml"}))
    (d / "telemetry_1e9.yaml").write_text(_mission_with(safety__telemetry_timeout_s=1e9))
    (d / "gains_1e308.yaml").write_text(_mission_with(controller={"name": "fxt", "gains": {"c1": 1e308}}))
    (d / "land_only.yaml").write_text(_mission_with(segments=[{"type": "land"}]))
    (d / "existing_file").write_text("not a directory\n")
    _hover_log(d / "header_only", 0)
    _hover_log(d / "hover", 60)
    # a campaign whose run file was cut off (a copy interrupted, a full disk in an older version)
    camp = d / "campaign"
    (camp / "runs" / "fxt").mkdir(parents=True)
    spec = CampaignSpec(case="2", duration_s=0.1, seed=1)
    (camp / "campaign.json").write_text(json.dumps(spec.to_dict(), indent=2, sort_keys=True))
    (camp / "runs" / "fxt" / "00000.json").write_text('{"controller": "fxt", "rmse_pos')
    # a plan whose points lie 9.999 km north: inside the importer's reach only without a margin
    far = 47.0 + 9999.0 / 111_200.0
    (d / "far.plan").write_text(_plan(10.0, [(22, [0, 0, 0, None, 47.0, 8.0, 3.0]),
                                             (16, [0, 0, 0, None, far, 8.0, 3.0]),
                                             (21, [0, 0, 0, None, 0, 0, 0])]))
    return d


@pytest.fixture(scope="module")
def unwritable(tmp_path_factory) -> Path:
    """A directory nothing can be created in (permission bits, or a file system that refuses
    even root); skipped where neither exists."""
    if os.geteuid() != 0:
        d = tmp_path_factory.mktemp("readonly")
        d.chmod(0o555)
        yield d
        d.chmod(0o755)
        return
    d = Path("/sys")  # sysfs: root cannot create entries in it
    try:
        (d / "offboard-fxt-probe").mkdir()
    except OSError:
        yield d
        return
    (d / "offboard-fxt-probe").rmdir()
    pytest.skip("no unwritable directory on this machine")


def _snapshot(root: Path) -> dict:
    """Every entry under ``root``: files with their size and time, folders by name."""
    return {str(p.relative_to(root)): (p.stat().st_size, p.stat().st_mtime_ns) if p.is_file()
            else "dir" for p in root.rglob("*")}


class Refusal:
    """Runs one command in a fresh working folder and checks the refusal."""

    def __init__(self, capsys, monkeypatch, work: Path, data: Path):
        self.capsys, self.monkeypatch, self.work, self.data = capsys, monkeypatch, work, data

    def run(self, prog: str, argv: list[str]):
        self.monkeypatch.chdir(self.work)
        self.monkeypatch.setattr(sys, "argv", [prog, *argv])
        self.capsys.readouterr()
        try:
            code = (plant_main if prog == "sitl-plant" else fxt_main)(argv)
        except SystemExit as exc:  # argparse's own refusals
            code = exc.code
        out, err = self.capsys.readouterr()
        return code, out, err

    def check(self, prog: str, argv: list[str], fragment: str, code: int = 2) -> str:
        before_work, before_data = _snapshot(self.work), _snapshot(self.data)
        got, _, err = self.run(prog, argv)
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert got == code, f"{prog} {argv}: exit {got}, stderr {err!r}"
        assert "Traceback" not in err
        assert len(lines) == 1, f"{prog} {argv}: expected one line, got {lines}"
        assert fragment in lines[0], f"{prog} {argv}: {fragment!r} not in {lines[0]!r}"
        assert _snapshot(self.work) == before_work, f"{prog} {argv} wrote {_snapshot(self.work)}"
        assert _snapshot(self.data) == before_data, f"{prog} {argv} changed its inputs"
        return lines[0]


@pytest.fixture
def refused(capsys, monkeypatch, tmp_path, data):
    work = tmp_path / "work"
    work.mkdir()
    return Refusal(capsys, monkeypatch, work, data)


# --------------------------------------------------------------------------- the table

FLY = ["fly", "udpout://127.0.0.1:9", "--quiet", "--mission"]  # refused before any socket opens (udpout takes no port first)

CASES = {
    # vehicle and airframe files recognised by content
    "demo --vehicle MISSION": (["demo", "--quiet", "--vehicle", "{d}/paper_helix.yaml"],
                               "found a mission file"),
    "fly --vehicle MISSION": ([*FLY, "{d}/paper_helix.yaml", "--vehicle", "{d}/paper_helix.yaml"],
                              "found a mission file"),
    "convert --airframe MISSION": (["mission", "convert", "{d}/plan.plan", "--airframe",
                                    "{d}/paper_helix.yaml", "-o", "out.yaml"], "found a mission file"),
    "identify --airframe MISSION": (["identify", "udpout://127.0.0.1:9", "--airframe",
                                     "{d}/paper_helix.yaml"], "found a mission file"),
    "mission vehicle.file MISSION": (["mission", "check", "{d}/mission_names_mission.yaml"],
                                     "found a mission file"),
    "vehicle file without hover_thrust": (["mission", "check", "{d}/plan.plan", "--airframe",
                                           "{d}/vehicle_no_hover.yaml"], "found no hover_thrust"),
    "vehicle file naming an airframe": (["mission", "check", "{d}/plan.plan", "--airframe",
                                         "{d}/vehicle_names_airframe.yaml"], "vehicle.airframe"),
    "airframe without inertia and rotors": (["mission", "check", "{d}/plan.plan", "--airframe",
                                             "{d}/airframe_partial.yaml"],
                                            "lacks inertia_kg_m2, rotors"),
    "vehicle file mass 1e6": (["mission", "check", "{d}/plan.plan", "--airframe",
                               "{d}/vehicle_heavy.yaml"], "vehicle.mass_kg"),
    "demo --vehicle BINARY": (["demo", "--quiet", "--vehicle", "{d}/binary.yaml"], "expected UTF-8 text"),
    "demo --airframe BINARY": (["demo", "--quiet", "--airframe", "{d}/binary.yaml"], "expected UTF-8 text"),
    "fly --vehicle BINARY": ([*FLY, "{d}/paper_helix.yaml", "--vehicle", "{d}/binary.yaml"],
                             "expected UTF-8 text"),
    "check --airframe BINARY": (["mission", "check", "{d}/plan.plan", "--airframe", "{d}/binary.yaml"],
                                "expected UTF-8 text"),
    "sitl-plant --airframe BINARY": (["sitl-plant", "--quiet", "--airframe", "{d}/binary.yaml"],
                                     "expected UTF-8 text"),
    # bounded parsing
    "fly --vehicle BOMB": ([*FLY, "{d}/paper_helix.yaml", "--vehicle", "{d}/bomb.yaml"], "aliases"),
    "sitl-plant --airframe BOMB": (["sitl-plant", "--quiet", "--airframe", "{d}/bomb.yaml"], "aliases"),
    "mission check 5 MB": (["mission", "check", "{d}/big.yaml"], "expected at most 4 MB"),
    # numbers in files
    "telemetry_timeout_s 1e9": (["mission", "check", "{d}/telemetry_1e9.yaml"],
                                "safety.telemetry_timeout_s"),
    "gains 1e308": (["mission", "check", "{d}/gains_1e308.yaml"], "controller.gains.c1"),
    "only a land segment": (["mission", "check", "{d}/land_only.yaml"], "leaves the ground"),
    "hoverSpeed 0": (["mission", "check", "{d}/hs_zero.plan"], "mission.hoverSpeed"),
    "hoverSpeed -1": (["mission", "check", "{d}/hs_negative.plan"], "mission.hoverSpeed"),
    "hoverSpeed NaN": (["mission", "check", "{d}/hs_nan.plan"], "mission.hoverSpeed"),
    "convert X -o X": (["mission", "convert", "{d}/plan.plan", "-o", "{d}/plan.plan"],
                       "is the plan being converted"),
    # numbers on the command line
    "fly --rate 10000": ([*FLY, "{d}/paper_helix.yaml", "--rate", "10000"], "--rate"),
    "fly --hover-thrust 1.5": ([*FLY, "{d}/paper_helix.yaml", "--hover-thrust", "1.5"],
                               "argument --hover-thrust"),
    "demo --speed 1000": (["demo", "--speed", "1000"], "argument --speed"),
    "identify --mass-kg 1e6": (["identify", "udpout://127.0.0.1:9", "--mass-kg", "1e6"], "--mass-kg"),
    "identify --hover-thrust 1.5": (["identify", "udpout://127.0.0.1:9", "--hover-thrust", "1.5"],
                                    "--hover-thrust"),
    "demo wind 1e6": (["demo", "--disturbance", "wind:1e6,0,0"], "within +-50 m/s"),
    "sitl-plant wind 1e6": (["sitl-plant", "--quiet", "--disturbance", "wind:1e6,0,0"], "within +-50 m/s"),
    "sim --duration 0.001": (["sim", "--duration", "0.001", "--out", "o"], "--duration"),
    "sim --duration 1e9": (["sim", "--duration", "1e9", "--out", "o"], "--duration"),
    "compare --duration 0.001": (["compare", "--duration", "0.001", "--out", "o"], "--duration"),
    "campaign --duration 0.001": (["campaign", "--duration", "0.001", "--out", "o"], "--duration"),
    "campaign --duration 1e9": (["campaign", "--duration", "1e9", "--out", "o"], "--duration"),
    "compare --seed -1": (["compare", "--seed", "-1", "--out", "o"], "--seed"),
    "campaign --seed -1": (["campaign", "--seed", "-1", "--out", "o"], "--seed"),
    "campaign last seed beyond 2**32": (["campaign", "--seed", "4294967295", "--runs", "2", "--out", "o"],
                                        "--seed 4294967295 with --runs 2"),
    # outputs that cannot be written, and inputs with nothing in them
    "plot --out FILE": (["plot", "{d}/hover", "--out", "{d}/existing_file"], "is a file"),
    "plot --out READONLY": (["plot", "{d}/hover", "--out", "{ro}/figs"], "cannot write in"),
    "demo --out FILE": (["demo", "--quiet", "--out", "{d}/existing_file"], "is a file"),
    "demo --out READONLY": (["demo", "--quiet", "--out", "{ro}/demo"], "cannot write in"),
    "campaign --out FILE": (["campaign", "--out", "{d}/existing_file"], "is a file"),
    "campaign --out READONLY": (["campaign", "--out", "{ro}/camp"], "cannot write in"),
    "sim --out FILE": (["sim", "--out", "{d}/existing_file", "--duration", "0.1"], "is a file"),
    "identify --log --out READONLY": (["identify", "--log", "{d}/hover", "--out", "{ro}/v.yaml"],
                                      "cannot write in"),
    "identify --log --out DIR": (["identify", "--log", "{d}/hover", "--out", "{d}"], "is a directory"),
    "identify --log HEADER ONLY": (["identify", "--log", "{d}/header_only"], "no rows"),
    "campaign resume, cut-off run file": (["campaign", "--out", "{d}/campaign", "--case", "2",
                                           "--duration", "0.1", "--runs", "1", "--controllers", "fxt",
                                           "--workers", "1"], "00000.json: not a finished run"),
    # messages that name the cause, and only what the user wrote
    "unresolvable host": (["fly", "udpout://nosuchhost.invalid:14550", "--quiet", "--mission",
                           "{d}/paper_helix.yaml"], "cannot resolve host 'nosuchhost.invalid'"),
    "identify: vehicle the mission cannot fly": (["identify", "udpout://127.0.0.1:9", "--airframe",
                                                  "{d}/vehicle_weak.yaml", "--mass-kg", "5"],
                                                 "--mass-kg 5.0: thrust_max_n"),
    "plan at 10 km: the item, not the geofence": (["mission", "check", "{d}/far.plan"],
                                                  "mission.items[1].params[4]"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_each_reviewed_bad_input_is_one_line_exit_2_and_writes_nothing(case, refused, data, request):
    argv, fragment = CASES[case]
    if any("{ro}" in a for a in argv):
        ro = str(request.getfixturevalue("unwritable"))
        argv = [a.replace("{ro}", ro) for a in argv]
    argv = [a.replace("{d}", str(data)) for a in argv]
    prog = "sitl-plant" if argv[0] == "sitl-plant" else "offboard-fxt"
    line = refused.check(prog, argv[1:] if prog == "sitl-plant" else argv, fragment)
    # an error names the user's files and options, never a generated one
    assert "identify_mission.yaml" not in line and "safety.geofence" not in line


def test_a_refused_convert_leaves_its_plan_and_writes_no_mission(refused, data):
    # GIVEN a plan converted onto itself WHEN refused THEN the plan is intact (snapshot) ...
    refused.check("offboard-fxt", ["mission", "convert", str(data / "plan.plan"), "-o",
                                   str(data / "plan.plan")], "plan being converted")
    assert json.loads((data / "plan.plan").read_text())["fileType"] == "Plan"


def test_the_alias_bomb_is_refused_at_once_in_a_real_process(tmp_path, data):
    # GIVEN the 324-byte bomb (387 million values once expanded) WHEN checked as a user would
    # THEN one line, exit 2, well within the 60 s given (unbounded, it grew to 24 GB in 7 min)
    r = subprocess.run([sys.executable, "-m", "offboard_fxt.cli", "mission", "check",
                        str(data / "bomb.yaml")], capture_output=True, text=True, timeout=60,
                       cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and "YAML aliases" in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_demo_refuses_a_mission_as_its_vehicle_in_a_real_process(tmp_path, data):
    # GIVEN `demo --vehicle missions/paper_helix.yaml` (it used to fly hover thrust 0.5 against
    # the 0.58 really needed and report OK) THEN refused before the plant starts, no run folder
    r = subprocess.run([sys.executable, "-m", "offboard_fxt.cli", "demo", "--quiet", "--vehicle",
                        str(data / "paper_helix.yaml")], capture_output=True, text=True,
                       timeout=120, cwd=tmp_path)
    assert r.returncode == 2 and "found a mission file" in r.stderr, r.stderr
    assert r.stderr.count("\n") == 1 and "starting sitl-plant" not in r.stderr
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- user strings


@pytest.mark.parametrize("name", ["survey [v2]", "a [/bold] b [/", "[red]x[/red]"])
def test_user_strings_print_as_written_in_tables(name, tmp_path, capsys, monkeypatch):
    # GIVEN a mission named with rich markup characters WHEN checked THEN exit 0 and the name is
    # printed as written (it used to vanish, or crash the table after a flight)
    m = tmp_path / "m.yaml"
    m.write_text(_mission_with(name=name))
    monkeypatch.setenv("COLUMNS", "200")
    assert fxt_main(["mission", "check", str(m)]) == 0
    assert f"mission {name} (" in capsys.readouterr().out
    from offboard_fxt.runtime.cli import print_summary

    summary = {"mission": name, "ok": False, "result": "failed", "error": f"could not read {name}",
               "final_phase": "failed", "takeoff": {},
               "tracking": {"rmse_m": None, "peak_m": None, "settle_s": None, "duration_s": 0.0,
                            "settle_band_m": 0.1},
               "hover_thrust": {"configured": 0.6, "implied_by_observer": None},
               "link": {"state_age_ms": {"p50": None, "p99": None}, "rtt_ms_p50": None,
                        "compute_ms": {"p50": None, "p99": None},
                        "setpoint_rate_hz_vehicle_time": None, "speed_factor": 1.0,
                        "saturated_ticks": 0}}
    print_summary(summary, "fly")
    out = capsys.readouterr().out
    assert f"offboard-fxt fly: {name}" in out and f"could not read {name}" in out


# --------------------------------------------------------------------------- generated inputs


def _commands():
    """(prog, subcommand words, parser) of every command of both command lines."""
    out = [("sitl-plant", [], plant_parser())]

    def walk(p, words):
        subs = [a for a in p._actions if a.__class__.__name__ == "_SubParsersAction"]
        if not subs:
            out.append(("offboard-fxt", words, p))
        for a in subs:
            for name, sp in a.choices.items():
                walk(sp, [*words, name])

    walk(build_parser(), [])
    return out


COMMANDS = _commands()
NUMERIC = [(prog, words, a.option_strings[-1], a.type) for prog, words, p in COMMANDS
           for a in p._actions if isinstance(a.type, cliargs.Number)]


def test_every_numeric_option_of_every_command_is_bounded():
    # GIVEN every option of offboard-fxt and sitl-plant THEN none takes a number without bounds
    # (float, int, or an open-ended type), and the table of bounded ones covers every command
    # that has numbers
    unbounded = [(prog, words, a.option_strings) for prog, words, p in COMMANDS for a in p._actions
                 if a.type in (float, int, cliargs.finite, cliargs.positive, cliargs.nonneg)]
    assert unbounded == []
    having = {(prog, tuple(words)) for prog, words, _, _ in NUMERIC}
    assert {("offboard-fxt", ("fly",)), ("offboard-fxt", ("demo",)), ("offboard-fxt", ("sim",)),
            ("offboard-fxt", ("compare",)), ("offboard-fxt", ("campaign",)),
            ("offboard-fxt", ("identify",)), ("offboard-fxt", ("mission", "check")),
            ("sitl-plant", ())} <= having
    for *_, t in NUMERIC:
        assert t.lo < t.hi and all(map(lambda x: abs(x) < 1e12, (t.lo, t.hi)))


def _outside(t: cliargs.Number):
    """Text values an option of bounds ``t`` must refuse."""
    span = t.hi - t.lo
    below = st.floats(t.lo - 10 * span - 1, t.lo, exclude_max=not t.lo_open)
    above = st.floats(t.hi, t.hi + 10 * span + 1, exclude_min=not t.hi_open)
    nums = st.one_of(below, above).filter(lambda v: not t.contains(v))
    text = nums.map(lambda v: str(int(v)) if t.integer and v == int(v) else repr(v))
    junk = st.sampled_from(["nan", "inf", "-inf", "", "1,5", "0x10", "1e999", "ten"])
    if t.integer:
        junk = st.one_of(junk, st.sampled_from(["1.5", "1e3"]))
    return st.one_of(text, junk)


# required arguments that let a command parse up to its numbers (and, were a bad number ever
# taken, end it at once: no mission file, a plant that stops after 10 ms)
_REQUIRED = {("fly",): ["udpout://127.0.0.1:9", "--mission", "m.yaml"], ("plot",): ["log", "--out", "o"],
             ("demo",): ["--mission", "m.yaml"], (): ["--quiet", "--duration=0.01"],
             ("sim",): ["--out", "o"], ("compare",): ["--out", "o"], ("campaign",): ["--out", "o"],
             ("study",): ["--out", "o"],
             ("mission", "check"): ["m.yaml"], ("mission", "plot"): ["m.yaml", "--out", "o"],
             ("mission", "convert"): ["p.plan", "-o", "m.yaml"]}


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_generated_out_of_range_numbers_are_refused_by_every_command(data, refused):
    # GIVEN any numeric option of any command and a value outside its bounds (or no number)
    prog, words, opt, t = data.draw(st.sampled_from(NUMERIC))
    value = data.draw(_outside(t))
    argv = [*words, *_REQUIRED.get(tuple(words), []), f"{opt}={value}"]
    # THEN one line naming the option, exit 2, nothing written
    refused.check(prog, argv, f"argument {opt}")


def _junk_yaml():
    leaf = st.one_of(st.none(), st.booleans(), st.floats(allow_nan=True), st.integers(),
                     st.text(max_size=8))
    tree = st.recursive(leaf, lambda c: st.lists(c, max_size=4) | st.dictionaries(
        st.sampled_from(["vehicle", "segments", "mass_kg", "hover_thrust", "rotors", "airframe",
                         "file", "inertia_kg_m2", "name", "x"]), c, max_size=5), max_leaves=20)
    as_text = tree.map(lambda v: yaml.safe_dump(v))
    raw = st.binary(max_size=300)
    return st.one_of(as_text, raw.map(lambda b: b.decode("latin-1")), st.just(BOMB))


FILE_COMMANDS = [
    ("offboard-fxt", ["mission", "check", "{plan}", "--airframe", "{f}"]),
    ("offboard-fxt", ["mission", "convert", "{plan}", "--airframe", "{f}", "-o", "out.yaml"]),
    ("offboard-fxt", ["fly", "udpout://127.0.0.1:9", "--quiet", "--mission", "{helix}", "--vehicle", "{f}"]),
    ("offboard-fxt", ["demo", "--quiet", "--vehicle", "{f}"]),
    ("offboard-fxt", ["identify", "udpout://127.0.0.1:9", "--airframe", "{f}"]),
    ("offboard-fxt", ["mission", "check", "{f}"]),
    ("offboard-fxt", ["plot", "{f}", "--out", "figs"]),
    ("offboard-fxt", ["identify", "--log", "{f}"]),
    ("sitl-plant", ["--quiet", "--airframe", "{f}"]),
]


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(content=_junk_yaml(), which=st.sampled_from(FILE_COMMANDS))
def test_generated_files_are_refused_by_every_command_that_reads_one(content, which, refused, data,
                                                                     tmp_path_factory):
    # GIVEN a random mapping, list, scalar, binary text or alias bomb as the file a command reads
    # (a vehicle, an airframe, a mission, a flight log)
    d = tmp_path_factory.mktemp("generated")
    f = d / "file.yaml"
    f.write_bytes(content.encode("utf-8", "surrogateescape"))
    prog, argv = which
    argv = [a.replace("{f}", str(f)).replace("{plan}", str(data / "plan.plan"))
            .replace("{helix}", str(data / "paper_helix.yaml")) for a in argv]
    # THEN it is refused in one line naming the file (or an option about it), exit 2, nothing
    # written anywhere
    line = refused.check(prog, argv, "error:")
    assert str(f) in line or "--" in line, line
