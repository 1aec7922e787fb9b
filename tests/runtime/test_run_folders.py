"""Run folders that cannot collide, and files checked before the flight: the claim itself
(threads racing for one name), the commands refusing a folder holding another run, and two real
demos started together."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from offboard_fxt.errors import UserError
from offboard_fxt.runtime.plant_process import free_port
from offboard_fxt.runtime.rundir import RUN_FILE, RunDir, write_atomic

from .conftest import MISSIONS

ENV = dict(os.environ, MPLBACKEND="Agg", PYTHONUNBUFFERED="1")
CLI = [sys.executable, "-m", "offboard_fxt.cli"]
SAME_SECOND = Path(__file__).parent / "same_second"


def _run(args, timeout=60, cwd=None):
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout, env=ENV, cwd=cwd)


def test_runs_claiming_default_folders_at_the_same_instant_get_one_each(tmp_path):
    # GIVEN 40 threads released together, each claiming a default "demo" folder
    barrier = threading.Barrier(40)
    got: list[Path] = []
    lock = threading.Lock()

    def claim():
        barrier.wait()
        run = RunDir.claim(None, "demo", root=tmp_path / "runs")
        with lock:
            got.append(run.path)

    threads = [threading.Thread(target=claim) for _ in range(40)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    # THEN 40 distinct folders, each with its own claim file naming this process
    assert len(got) == 40 and len(set(got)) == 40
    for p in got:
        assert json.loads((p / RUN_FILE).read_text())["pid"] == os.getpid()
    # AND the names carry milliseconds, a suffix only where the same millisecond was taken
    names = sorted(p.name for p in got)
    assert all(n.startswith("demo-") and "." in n for n in names)


def test_a_named_folder_is_claimed_once_and_must_be_new_or_empty(tmp_path):
    # GIVEN an empty folder the user made, claimed by one run
    (tmp_path / "empty").mkdir()
    run = RunDir.claim(tmp_path / "empty", "fly", option="--log")
    assert not run.created and (run.path / RUN_FILE).exists()
    # THEN a second claim of it is refused (it holds the first run's claim)
    with pytest.raises(UserError, match="already holds run.json"):
        RunDir.claim(tmp_path / "empty", "fly", option="--log")
    # AND a folder holding files, or a file, is refused with its name and contents
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "flight.csv").write_text("t_s\n1\n")
    with pytest.raises(UserError, match=r"--log .*old: the folder already holds flight.csv"):
        RunDir.claim(tmp_path / "old", "fly", option="--log")
    (tmp_path / "afile").write_text("x")
    with pytest.raises(UserError, match="is a file, not a directory"):
        RunDir.claim(tmp_path / "afile", "fly", option="--log")
    # AND a run that flew nothing leaves the folder as it found it
    with RunDir.claim(tmp_path / "new", "fly") as r2:
        (r2.path / "plant.log").write_text("x")
    assert not (tmp_path / "new").exists()
    (tmp_path / "empty2").mkdir()
    with RunDir.claim(tmp_path / "empty2", "fly") as r3:
        pass
    assert (tmp_path / "empty2").is_dir() and not any((tmp_path / "empty2").iterdir()) and not r3.created


def test_write_atomic_replaces_whole_and_leaves_nothing_on_failure(tmp_path):
    p = tmp_path / "summary.json"
    write_atomic(p, "old\n")
    write_atomic(p, "new\n")
    assert p.read_text() == "new\n"
    assert [q.name for q in tmp_path.iterdir()] == ["summary.json"]
    with pytest.raises(OSError):
        write_atomic(tmp_path / "missing" / "x.json", "y")


def test_fly_refuses_a_log_folder_holding_an_earlier_flight_before_it_connects(tmp_path):
    # GIVEN a folder holding an earlier flight's log
    old = tmp_path / "log"
    old.mkdir()
    (old / "flight.csv").write_text("t_s\n1.0\n")
    port = free_port()
    r = _run(["fly", f"udpin://127.0.0.1:{port}", "--mission", str(MISSIONS / "hop.yaml"),
              "--log", str(old), "--quiet"], timeout=30)
    # THEN one line, exit 2, the old flight untouched (before: the flight wrote over it)
    assert r.returncode == 2, r.stderr
    assert "already holds flight.csv" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert (old / "flight.csv").read_text() == "t_s\n1.0\n" and sorted(p.name for p in old.iterdir()) == ["flight.csv"]


@pytest.mark.network
def test_identify_refuses_a_reused_dir_and_an_unwritable_out_before_flying(tmp_path):
    """GIVEN ``identify`` with a --dir holding an earlier identification flight, or an --out under
    a file (no folder can be made there), and no vehicle at the URL
    THEN each is refused at once (exit 2, one line) and the earlier flight's files are untouched;
    before, identify overwrote the earlier mission file and waited 15 s for a heartbeat (and with
    a vehicle flew its whole 44 s flight before failing to write --out)."""
    old = tmp_path / "id1"
    old.mkdir()
    for name in ("flight.csv", "identify_mission.yaml", "vehicle.yaml"):
        (old / name).write_text(f"earlier {name}\n")
    port = free_port()
    r = _run(["identify", f"udpin://127.0.0.1:{port}", "--dir", str(old), "--quiet"], timeout=30)
    assert r.returncode == 2, r.stderr
    assert "already holds flight.csv" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert all((old / n).read_text() == f"earlier {n}\n" for n in ("flight.csv", "identify_mission.yaml", "vehicle.yaml"))
    (tmp_path / "afile").write_text("x")
    r = _run(["identify", f"udpin://127.0.0.1:{port}", "--out", str(tmp_path / "afile" / "v.yaml"),
              "--dir", str(tmp_path / "id2"), "--quiet"], timeout=30)
    assert r.returncode == 2, r.stderr
    assert "--out" in r.stderr and "is a file, not a directory" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "id2").exists()


def _rows_consistent(path: Path) -> tuple[int, int]:
    """(rows, rows whose cell count differs from the header's)."""
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    n = len(rows[0])
    return len(rows) - 1, sum(1 for r in rows[1:] if len(r) != n)


@pytest.mark.network
@pytest.mark.timeout(240)
def test_two_demos_started_together_fly_into_their_own_folders(tmp_path):
    """GIVEN two ``demo`` processes started together from one directory, in one calendar second
    (default folders, the issue's reproduction with the short hop at x2)
    THEN two run folders (the same second; the milliseconds, or a suffix, tell them apart), each with one flight's log (every row as wide as the header), its own
    summary and figures, and both report OK. Before: names had one-second resolution, both flew
    into one folder, the log interleaved rows of both, one summary overwrote the other."""
    args = [*CLI, "demo", "--quiet", "--speed", "2", "--mission", str(MISSIONS / "hop.yaml")]
    # both name their folder about 2 s after they start, a few hundred ms apart: in the same
    # calendar second only by chance. same_second/sitecustomize.py fixes the calendar second
    # (time.localtime/strftime) for both; their clocks and the milliseconds stay real.
    env = dict(ENV, OFFBOARD_FXT_TEST_SECOND=str(int(time.time())),
               PYTHONPATH=os.pathsep.join(p for p in (str(SAME_SECOND), ENV.get("PYTHONPATH")) if p))
    procs = [subprocess.Popen(args, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for _ in range(2)]
    outs = [p.communicate(timeout=200) for p in procs]
    for p, (out, err) in zip(procs, outs, strict=True):
        assert p.returncode == 0, err[-2000:]
        assert "OK" in out
    folders = sorted((tmp_path / "runs").iterdir())
    assert len(folders) == 2, folders
    pids = set()
    for d in folders:
        rows, bad = _rows_consistent(d / "flight.csv")
        assert rows > 100 and bad == 0, (d, rows, bad)
        assert json.loads((d / "summary.json").read_text())["ok"]
        assert len(list((d / "figures").glob("*.png"))) == 7
        pids.add(json.loads((d / RUN_FILE).read_text())["pid"])
    assert pids == {p.pid for p in procs}
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(int(env["OFFBOARD_FXT_TEST_SECOND"])))
    assert all(d.name.startswith(f"demo-{stamp}.") for d in folders), folders


@pytest.mark.network
@pytest.mark.timeout(240)
def test_two_demos_given_one_out_folder_fly_once_and_refuse_once(tmp_path):
    """GIVEN two ``demo`` processes started together with the same ``--out``
    THEN one flies into it and the other is refused before its plant starts (exit 2, one line
    naming the folder); the folder holds one flight whose rows are all as wide as the header.
    Before: both flew into the folder and wrote one log between them."""
    out = tmp_path / "demo"
    args = [*CLI, "demo", "--quiet", "--speed", "2", "--mission", str(MISSIONS / "hop.yaml"), "--out", str(out)]
    procs = [subprocess.Popen(args, cwd=tmp_path, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for _ in range(2)]
    outs = [p.communicate(timeout=200) for p in procs]
    codes = sorted(p.returncode for p in procs)
    assert codes == [0, 2], [e[-1500:] for _, e in outs]
    refused = next(e for p, (_, e) in zip(procs, outs, strict=True) if p.returncode == 2)
    assert len(refused.strip().splitlines()) == 1 and f"--out {out}" in refused, refused
    rows, bad = _rows_consistent(out / "flight.csv")
    assert rows > 100 and bad == 0
    flew = next(p for p in procs if p.returncode == 0)
    assert json.loads((out / RUN_FILE).read_text())["pid"] == flew.pid


def test_a_default_folder_that_flew_nothing_takes_its_runs_folder_with_it(tmp_path):
    # GIVEN no runs/ yet WHEN a run claims a default folder and flies nothing
    with RunDir.claim(None, "fly", root=tmp_path / "runs"):
        pass
    # THEN neither its folder nor the runs/ it created is left
    assert not (tmp_path / "runs").exists()
    # AND a runs/ holding another run stays
    (tmp_path / "runs" / "older").mkdir(parents=True)
    with RunDir.claim(None, "fly", root=tmp_path / "runs"):
        pass
    assert [p.name for p in (tmp_path / "runs").iterdir()] == ["older"]
