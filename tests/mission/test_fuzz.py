"""Fuzzing: broken mission YAML, .plan JSON and WPL text give only clean one-line errors."""

from __future__ import annotations

import os
import subprocess
import sys

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from offboard_fxt.errors import UserError
from offboard_fxt.mission import load_mission

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SOURCES = {
    ext: open(os.path.join(ROOT, "missions", name), encoding="utf-8").read()
    for ext, name in ((".yaml", "square.yaml"), (".plan", "survey_box.plan"))
}
SOURCES[".waypoints"] = (
    "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.39774\t8.54559\t488.0\t1\n"
    "1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t3.0\t1\n2\t0\t3\t16\t0\t0\t0\t0\t47.39776\t8.54562\t3.0\t1\n"
    "3\t0\t3\t21\t0\t0\t0\t0\t0\t0\t0\t1\n"
)
NASTY = [
    "",
    "\x00",
    "nan",
    ".inf",
    "-1",
    "1e999",
    "[",
    "]",
    "{",
    "}",
    ":",
    "- ",
    "\t",
    "\n",
    "'",
    '"',
    "&a",
    "*a",
    "!!python/object:os.system",
    "null",
    "true",
    "ÿ",
    "0x10",
    "1e3",
    ",",
    "#",
    "1" + "0" * 400,  # an integer beyond the float range
    "-0",
    "1e-300",
    "999999",
]


@st.composite
def _mutated(draw):
    ext = draw(st.sampled_from(sorted(SOURCES)))
    text = SOURCES[ext]
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["truncate", "delete", "insert", "replace_number"]))
        i = draw(st.integers(0, len(text)))
        if op == "truncate":
            text = text[:i]
        elif op == "delete":
            text = text[:i] + text[i + draw(st.integers(1, 20)) :]
        elif op == "insert":
            text = text[:i] + draw(st.sampled_from(NASTY) | st.text(max_size=5)) + text[i:]
        else:
            digits = [k for k, c in enumerate(text) if c.isdigit()]
            if digits:
                k = draw(st.sampled_from(digits))
                text = text[:k] + draw(st.sampled_from(NASTY)) + text[k + 1 :]
    return ext, text


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_mutated())
def test_broken_files_raise_only_clean_one_line_user_errors(tmp_path_factory, case):
    ext, text = case
    path = tmp_path_factory.mktemp("fuzz") / f"m{ext}"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    try:
        load_mission(str(path), warn=[].append)
    except UserError as exc:  # the only acceptable failure: one line naming the file
        msg = str(exc)
        assert "\n" not in msg and str(path) in msg and "Traceback" not in msg


def test_broken_files_through_the_cli_exit_2_with_one_line(tmp_path):
    cases = {  # two real subprocesses (each costs seconds of start-up)
        "trunc.plan": SOURCES[".plan"][:700],
        "nan.yaml": SOURCES[".yaml"].replace("speed_m_s: 1.0", "speed_m_s: .nan", 1),
    }
    for name, text in cases.items():
        p = tmp_path / name
        p.write_text(text)
        r = subprocess.run(
            [sys.executable, "-m", "offboard_fxt.cli", "mission", "check", str(p)],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert r.returncode == 2, (name, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"offboard-fxt: error: {p}: "), r.stderr
        assert r.stdout == ""
