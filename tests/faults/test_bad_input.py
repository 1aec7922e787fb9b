"""Bad input: fuzzed CLI arguments, airframe files and flight logs give one clean error line with
exit code 2, never an escaped exception or a hang; hostile MAVLink bytes sent to the plant and to
the runtime change nothing.

The CLI examples run in one long-lived worker process (tests/faults/cli_worker.py) that calls the
real ``main`` functions; each answer must come within 20 s or the worker is killed and the
example fails as a hang. Mission files are fuzzed by tests/mission already.
"""

import json
import math
import os
import random
import select
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from offboard_fxt.runtime.plant_process import free_port

from .harness import REPO, assert_safe_outcome, fly_inprocess
from .plantpeer import PlantPeer, wait_ready

pytestmark = [pytest.mark.faults, pytest.mark.timeout(400)]

ANSWER_TIMEOUT_S = 20.0
X500 = REPO / "sitl_plant" / "airframes" / "x500.yaml"
MISSION = Path(__file__).parent / "missions" / "hover.yaml"


class Worker:
    """The long-lived CLI worker; restarted if it dies, and an example it dies on twice fails."""

    def __init__(self, log_path: Path):
        self.log_path = log_path
        self._start()

    def _start(self):
        env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(REPO))
        self._log = open(self.log_path, "a")  # noqa: SIM115 - closed in close()
        self.p = subprocess.Popen([sys.executable, str(Path(__file__).parent / "cli_worker.py")],
                                  stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._log,
                                  text=True, env=env, cwd=str(REPO))

    def _ask(self, prog, argv, timeout_s):
        try:
            self.p.stdin.write(json.dumps({"prog": prog, "argv": argv}) + "\n")
            self.p.stdin.flush()
        except BrokenPipeError:
            return None
        r, _, _ = select.select([self.p.stdout], [], [], timeout_s)
        if not r:
            self.p.kill()
            raise AssertionError(f"hang: {prog} {argv} gave no answer in {timeout_s} s")
        line = self.p.stdout.readline()
        return json.loads(line) if line else None

    def run(self, prog, argv, timeout_s=ANSWER_TIMEOUT_S):
        for _ in range(2):
            rep = self._ask(prog, argv, timeout_s)
            if rep is not None:
                return rep
            # the worker process is gone: restart it and try this example once more
            self.p.wait(10)
            self._log.close()
            self._start()
        raise AssertionError(f"{prog} {argv} ended the worker process twice (exit {self.p.returncode}); "
                             f"see {self.log_path}")

    def close(self):
        try:
            self.p.stdin.close()
        except BrokenPipeError:
            pass
        self.p.wait(10)
        self._log.close()


@pytest.fixture(scope="module")
def worker(tmp_path_factory):
    w = Worker(tmp_path_factory.mktemp("worker") / "worker.log")
    # warm-up: the plant compiles (or loads cached) numba kernels at its first boot, which can
    # take a minute on a loaded machine; the 20 s hang limit applies to the examples after it
    rep = w.run("sitl-plant", ["--port", str(free_port()), "--remote-port", str(free_port()), "--quiet",
                               "--duration", "0.1"], timeout_s=240)
    assert rep["code"] == 0 and not rep["escaped"], rep
    yield w
    w.close()


def _assert_clean_error(rep, argv, allow_ok=False):
    assert not rep["escaped"], f"{argv}: exception escaped:\n{rep['escaped']}"
    if allow_ok and rep["code"] == 0:
        return
    assert rep["code"] == 2, f"{argv}: exit {rep['code']}, stderr {rep['stderr']!r}"
    lines = [ln for ln in rep["stderr"].splitlines() if ln.strip()]
    assert len(lines) == 1, f"{argv}: expected one error line, got {lines}"
    assert "Traceback" not in rep["stderr"]


def _not_a_number(s: str) -> bool:
    try:
        v = float(s)
    except ValueError:
        return True
    return not math.isfinite(v) or v <= 0


# numbers no option accepts: not numbers, non-finite, zero or negative
BAD_NUMBERS = st.one_of(
    st.sampled_from(["nan", "inf", "-inf", "-1", "0", "", "1e999", "-0", "0x10", "1,5", "--", " "]),
    st.text(max_size=12).filter(_not_a_number),
)
# probabilities: the same minus zero (a valid loss), plus values above 1
def _zero(s: str) -> bool:
    try:
        return float(s) == 0.0
    except ValueError:
        return False


BAD_PROBABILITY = st.one_of(BAD_NUMBERS.filter(lambda s: not _zero(s)),
                            st.sampled_from(["1.5", "2", "100"]))
JUNK = st.text(min_size=0, max_size=20)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_fuzzed_offboard_fxt_arguments_give_one_line_and_exit_2(worker, data, tmp_path_factory):
    # GIVEN one broken argument in an otherwise valid fly / demo / plot command line
    port = str(free_port())
    base_fly = ["fly", f"udpin://127.0.0.1:{port}", "--mission", str(MISSION), "--quiet"]
    case = data.draw(st.sampled_from(["rate", "hover", "backend", "url", "mission", "key", "unknown",
                                      "demo_speed", "demo_loss", "demo_latency", "plot"]))
    if case == "rate":
        argv = base_fly + ["--rate", data.draw(st.one_of(BAD_NUMBERS, st.sampled_from(["5", "9.99"])))]
    elif case == "hover":
        argv = base_fly + ["--hover-thrust", data.draw(BAD_NUMBERS)]
    elif case == "backend":
        argv = base_fly + ["--backend", data.draw(JUNK.filter(lambda s: s not in ("pymavlink", "mavsdk")))]
    elif case == "url":
        argv = ["fly", "zz" + data.draw(JUNK), "--mission", str(MISSION), "--quiet"]
    elif case == "mission":
        d = tmp_path_factory.mktemp("m")
        f = d / "m.yaml"
        f.write_bytes(data.draw(st.binary(max_size=200)))
        argv = ["fly", f"udpin://127.0.0.1:{port}", "--mission", data.draw(st.sampled_from([str(f), str(d), str(d / "none.yaml")])), "--quiet"]
    elif case == "key":
        argv = base_fly + ["--signing-key", str(tmp_path_factory.mktemp("k") / "missing.key")]
    elif case == "unknown":
        argv = base_fly + ["--" + data.draw(st.text(alphabet="abcdefxyz-", min_size=3, max_size=10))]
    elif case.startswith("demo"):
        opt = {"demo_speed": "--speed", "demo_loss": "--loss", "demo_latency": "--latency-ms"}[case]
        val = data.draw(BAD_PROBABILITY if case == "demo_loss" else BAD_NUMBERS)
        if case == "demo_latency" and _zero(val):
            val = "-1"  # 0 ms latency is valid
        argv = ["demo", opt, val, "--quiet", "--out", str(tmp_path_factory.mktemp("o"))]
    else:
        d = tmp_path_factory.mktemp("p")
        f = d / "flight.csv"
        f.write_bytes(data.draw(st.binary(max_size=300)))
        argv = ["plot", str(f), "--out", str(d / "fig")]
    rep = worker.run("offboard-fxt", argv)
    # THEN one clean error line, exit code 2
    _assert_clean_error(rep, argv)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_fuzzed_sitl_plant_arguments_give_one_line_and_exit_2(worker, data, tmp_path_factory):
    # GIVEN one broken plant option (the rest valid, 0.2 s of plant time so a valid line ends)
    base = ["--port", str(free_port()), "--remote-port", str(free_port()), "--quiet", "--duration", "0.2"]
    opt = data.draw(st.sampled_from(["--speed", "--loss", "--latency-ms", "--physics-hz", "--port",
                                     "--outage", "--disturbance", "--mavlink", "--signing-key", "--log-rate"]))
    if opt == "--loss":
        val = data.draw(BAD_PROBABILITY)
    elif opt == "--latency-ms":
        val = data.draw(BAD_NUMBERS.filter(lambda s: not _zero(s)))
    elif opt == "--port":
        val = data.draw(st.one_of(st.sampled_from(["0", "65536", "-5", "x", ""]), st.integers(65536, 10**9).map(str)))
    elif opt == "--outage":
        val = data.draw(st.one_of(JUNK.filter(lambda s: s.count(":") != 1), st.sampled_from(["5:0", "-1:2", "nan:1", "1:inf", ":"])))
    elif opt == "--disturbance":
        val = data.draw(st.one_of(st.sampled_from(["case3", "wind:", "wind:1,2", "wind:a,b,c", "wind:nan,0,0"]), JUNK.map(lambda s: "x" + s)))
    elif opt == "--mavlink":
        val = "zz" + data.draw(JUNK)
        base = base[4:]
    elif opt == "--signing-key":
        f = tmp_path_factory.mktemp("k") / "key"
        f.write_bytes(data.draw(st.binary(max_size=80).filter(lambda b: len(b) != 32 and len(b.strip()) != 64)))
        val = str(f)
    else:
        val = data.draw(BAD_NUMBERS)
    argv = [*base, opt, val] if opt != "--port" else [opt, val, *base[2:]]
    rep = worker.run("sitl-plant", argv)
    _assert_clean_error(rep, argv)


def _junk_value():
    return st.one_of(
        st.none(), st.booleans(), st.text(max_size=10),
        st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6),
        st.lists(st.floats(allow_nan=True), max_size=4), st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
    )


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_fuzzed_airframe_files_give_one_line_and_exit_2(worker, data, tmp_path_factory):
    # GIVEN the x500 airframe with one field replaced by junk or removed, or plain garbage bytes
    doc = yaml.safe_load(X500.read_text())
    kind = data.draw(st.sampled_from(["replace", "delete", "rotor", "garbage"]))
    f = tmp_path_factory.mktemp("a") / "air.yaml"
    if kind == "garbage":
        f.write_bytes(data.draw(st.binary(max_size=300)))
    else:
        if kind == "rotor":
            r = data.draw(st.integers(0, len(doc["rotors"]) - 1))
            k = data.draw(st.sampled_from(["x_m", "y_m", "spin"]))
            doc["rotors"][r][k] = data.draw(_junk_value())
        else:
            k = data.draw(st.sampled_from(sorted(doc)))
            if kind == "delete":
                del doc[k]
            else:
                doc[k] = data.draw(_junk_value())
        f.write_text(yaml.safe_dump(doc))
    argv = ["--airframe", str(f), "--port", str(free_port()), "--remote-port", str(free_port()),
            "--quiet", "--duration", "0.2"]
    rep = worker.run("sitl-plant", argv)
    # THEN a clean one-line error (exit 2), or, if the mutation left it valid, a normal exit 0
    _assert_clean_error(rep, argv, allow_ok=True)


# --------------------------------------------------------------------------- hostile bytes
def _hostile_datagrams(seed: int = 7) -> list[bytes]:
    """Random bytes, truncated and bad-CRC frames, huge declared lengths, an oversize datagram,
    and well-formed frames from/for other systems."""
    rng = random.Random(seed)
    enc = mavlink2.MAVLink(None, srcSystem=42, srcComponent=1)
    good_sp = bytes(mavlink2.MAVLink_set_attitude_target_message(0, 1, 1, 7, [1, 0, 0, 0], 0, 0, 0, 0.9).pack(enc))
    good_arm = bytes(mavlink2.MAVLink_command_long_message(1, 1, 400, 0, 1, 21196, 0, 0, 0, 0, 0).pack(enc))
    out = [bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 300))) for _ in range(60)]
    for g in (good_sp, good_arm):
        out += [g[:n] for n in (1, 3, 9, 10, len(g) - 1)]  # truncated
        bad = bytearray(g)
        bad[-1] ^= 0xFF  # CRC
        out.append(bytes(bad))
        huge = bytearray(g)
        huge[1] = 255  # declared payload length 255 with a short payload
        out.append(bytes(huge))
    out.append(b"\xfd" * 65000)
    out.append(b"\xfe\xff" + bytes(300))  # MAVLink 1 header, length 255
    for tgt in (2, 3):
        enc2 = mavlink2.MAVLink(None, srcSystem=200, srcComponent=1)
        out.append(bytes(mavlink2.MAVLink_set_attitude_target_message(0, tgt, 1, 7, [1, 0, 0, 0], 0, 0, 0, 0.9).pack(enc2)))
        out.append(bytes(mavlink2.MAVLink_command_long_message(tgt, 1, 400, 0, 1, 21196, 0, 0, 0, 0, 0).pack(enc2)))
    return out


def _garbage_only(datagrams):
    """The datagrams that are not one well-formed frame addressed to system 1."""
    p = mavlink2.MAVLink(None)
    p.robust_parsing = True
    keep = []
    for d in datagrams:
        try:
            msgs = [m for m in (p.parse_buffer(d) or []) if m.get_type() != "BAD_DATA"]
        except Exception:  # noqa: BLE001
            msgs = []
        if not any(getattr(m, "target_system", None) == 1 for m in msgs):
            keep.append(d)
    return keep


def test_hostile_bytes_to_the_plant_change_nothing(tmp_path):
    with PlantPeer(tmp_path) as peer:
        wait_ready(peer)
        mode0 = peer.heartbeat().custom_mode
        # GIVEN garbage, broken frames and frames for other systems on the plant's port
        grams = _garbage_only(_hostile_datagrams())
        for d in grams:
            peer.conn.write(d)
        time.sleep(0.5)
        # THEN it still runs and answers, disarmed, in the same mode, no setpoint received
        assert peer.alive()
        hb = peer.heartbeat()
        assert hb is not None and not hb.base_mode & 128 and hb.custom_mode == mode0
        assert [r for r in peer.setpoints() if r["msg"] == "SET_ATTITUDE_TARGET"] == []
        peer.conn.mav.param_request_read_send(1, 1, b"MPC_THR_HOVER", -1)
        m = peer.conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=3)
        assert m is not None and abs(m.param_value - 0.6) < 1e-6


def test_hostile_bytes_to_the_runtime_during_a_flight_change_nothing(tmp_path):
    # GIVEN an attacker on another socket spraying the runtime's port during the hover
    grams = _hostile_datagrams(seed=11)
    sent = {"n": 0}

    def attack(ctx):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        p = ctx["proxy"]
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not (p.armed and p.t_vehicle_s > p.t_armed_s + 3.0):
            time.sleep(0.01)
        for _ in range(3):
            for d in grams:
                try:
                    s.sendto(d, ("127.0.0.1", ctx["port"]))
                    sent["n"] += 1
                except OSError:
                    pass
            time.sleep(0.2)
        s.close()

    res = fly_inprocess(tmp_path, during=attack)
    # THEN the flight completes as if nothing happened
    assert sent["n"] >= 3 * 60
    assert res.error is None, res.error
    assert res.summary["final_phase"] == "done"
    assert_safe_outcome(res)


def test_rotor_offset_limit_is_exactly_10_m(tmp_path):
    # GIVEN the x500 with rotor 0 moved along x to the limit and just beyond it
    from offboard_fxt.errors import ConfigError
    from sitl_plant.airframe import ROTOR_ARM_MAX_M, load_airframe

    assert ROTOR_ARM_MAX_M == 10.0
    for x, ok in ((10.0, True), (10.001, False), (-10.001, False)):
        doc = yaml.safe_load(X500.read_text())
        doc["rotors"][0]["x_m"] = x
        f = tmp_path / f"a{x}.yaml"
        f.write_text(yaml.safe_dump(doc))
        # THEN 10 m loads, beyond it is a one-line ConfigError naming the field
        if ok:
            assert load_airframe(f).rotors[0].x_m == x
        else:
            with pytest.raises(ConfigError, match=r"rotors\[0\]\.x_m"):
                load_airframe(f)
