"""The generated airframe family for sweeps, and every airframe reachable by name."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from offboard_fxt.cli import build_parser as offboard_parser
from offboard_fxt.errors import ConfigError
from sitl_plant.airframe import bundled_airframes, load_airframe
from sitl_plant.family import family_airframe
from sitl_plant.vehicle import SimVehicle
from tests.plant.conftest import free_udp_port


def test_family_text_builds_the_member_it_names():
    # GIVEN the documented example WHEN loaded THEN lag, thrust-to-weight, mass and attitude
    # factor are those written: tau 80 ms, hover 1 / 1.6, 1.5 kg, PX4's angle P halved
    a = load_airframe("family:lag=0.08,tw=1.6,mass=1.5,att=slow")
    assert a.motor_tau_up_s == a.motor_tau_down_s == 0.08
    assert a.hover_thrust == pytest.approx(1 / 1.6)
    assert a.max_thrust_n == pytest.approx(1.6 * 1.5 * 9.81)
    assert a.mass_kg == 1.5
    p = dict(a.autopilot_params)
    assert p["MC_ROLL_P"] == pytest.approx(6.5 * 0.5)
    # geometry scales with mass^(1/3), inertia with mass^(5/3) (sih_quadx at 1 kg)
    assert abs(a.rotors[0].x_m) == pytest.approx(0.2 * 1.5 ** (1 / 3))
    assert a.inertia_kg_m2[0] == pytest.approx(0.025 * 1.5 ** (5 / 3))


def test_family_default_member_is_sih_quadx():
    # GIVEN no keys WHEN built THEN it is PX4 SIH's quadx with PX4's default gains
    a, sih = load_airframe("family:"), load_airframe("sih_quadx")
    assert a.mass_kg == sih.mass_kg and a.inertia_kg_m2 == pytest.approx(sih.inertia_kg_m2)
    assert a.rotor_max_thrust_n == pytest.approx(sih.rotor_max_thrust_n)
    assert dict(a.autopilot_params)["MC_ROLLRATE_P"] == pytest.approx(0.15)
    assert a.estimate == sih.estimate
    assert load_airframe("family:est=none").estimate.is_truth


def test_family_ekf2_estimate_is_sih_quadx_ekf2s_reporting_and_ground_on_the_members_body():
    # GIVEN est=ekf2 WHEN built THEN the reporting model, IMU noise and SIH's own ground contact
    # are sih_quadx_ekf2's while lag and thrust-to-weight are the member's; its text round-trips
    from sitl_plant.family import family_text

    a, ekf2 = load_airframe("family:lag=0.08,est=ekf2"), load_airframe("sih_quadx_ekf2")
    assert a.estimate == ekf2.estimate and a.imu_noise == ekf2.imu_noise
    assert a.landing_gear.model == ekf2.landing_gear.model == "sih"
    assert a.motor_tau_up_s == 0.08 and a.hover_thrust == pytest.approx(ekf2.hover_thrust)
    assert load_airframe("family:lag=0.08").estimate != ekf2.estimate
    text = family_text(0.08, 1.6, 1.0, 1.0, "ekf2")
    assert text.endswith(",est=ekf2") and load_airframe(text).estimate == ekf2.estimate


@pytest.mark.parametrize(
    ("text", "key"),
    [("family:lag=0.5", "lag"), ("family:tw=1.0", "tw"), ("family:mass=20", "mass"),
     ("family:att=10", "att"), ("family:att=quick", "att"), ("family:wobble=1", "wobble"),
     ("family:lag", "lag"), ("family:est=maybe", "est"), ("family:lag=0.05,lag=0.06", "lag")],
)
def test_family_errors_name_the_text_the_key_and_the_value(text, key):
    with pytest.raises(ConfigError) as exc:
        load_airframe(text)
    assert text in str(exc.value) and key in str(exc.value)


def _hover_then_roll_step(af, step_deg=10.0):
    """Hover in the air, then a roll step: (height change over 2 s [m], time to 63 % [s])."""
    v = SimVehicle(af)
    s = v.state
    t_hover = af.mass_kg * af.g_m_s2 / 4
    v.state = type(s)(0.0, np.array([0.0, 0.0, -10.0]), np.zeros(3), s.q_wxyz, np.zeros(3),
                      np.full(4, t_hover), False, np.zeros(3))
    v.arm()
    v.set_attitude_target([1.0, 0.0, 0.0, 0.0], af.hover_thrust)
    v.step(2.0)
    dz = v.state.pos_ned_m[2] + 10.0
    h = math.radians(step_deg) / 2
    v.set_attitude_target([math.cos(h), math.sin(h), 0.0, 0.0], af.hover_thrust)
    for k in range(1, 2000):
        v.advance(1)
        if v.state.euler_rad()[0] >= 0.63 * math.radians(step_deg):
            return dz, k * v.dt_s
    return dz, math.inf


@pytest.mark.parametrize(
    ("lag", "tw", "mass"),
    [(0.01, 1.5, 0.5), (0.1, 1.5, 5.0), (0.01, 4.0, 5.0), (0.1, 4.0, 0.5), (0.05, 2.0, 1.0)],
)
def test_family_corners_hover_and_hold_attitude(lag, tw, mass):
    # GIVEN members at the corners of the sweep (lag 10-100 ms, T/W 1.5-4, mass 0.5-5 kg), no
    # estimate noise WHEN hovering at their hover thrust, then given a 10 deg roll step
    af = family_airframe(lag, tw, mass, estimate=False)
    dz, t63 = _hover_then_roll_step(af)
    # THEN the height holds (< 2 cm in 2 s) and the roll loop answers like sih_quadx's at every
    # corner (63 % within 0.25 s: the rate gains are rescaled to the torque authority)
    assert abs(dz) < 0.02
    assert t63 < 0.25


def test_family_attitude_factor_makes_the_loop_slower_or_faster():
    # GIVEN the same vehicle with att slow / default / fast THEN its roll step is slower / faster
    t = {att: _hover_then_roll_step(family_airframe(0.03, 2.0, 1.0, att=att, estimate=False))[1]
         for att in (0.5, 1.0, 2.0)}
    assert t[0.5] > 1.2 * t[1.0] > 1.2 * t[2.0], t


def test_every_bundled_airframe_and_a_family_member_load_by_name():
    names = bundled_airframes()
    assert {"x500", "sih_quadx", "arducopter_quad"} <= set(names)
    for n in names:
        assert load_airframe(n).name == n


def test_demo_accepts_the_airframe_and_estimate_overrides():
    args = offboard_parser().parse_args(
        ["demo", "--airframe", "sih_quadx", "--estimate-noise", "0.03", "--estimate-delay-ms", "20"]
    )
    assert (args.airframe, args.estimate_noise, args.estimate_delay_ms) == ("sih_quadx", 0.03, 20.0)


@pytest.mark.network
@pytest.mark.parametrize("name", ["x500", "sih_quadx", "arducopter_quad", "family:lag=0.02,tw=3,mass=2,att=fast"])
def test_sitl_plant_runs_every_airframe_by_name(name):
    # GIVEN sitl-plant with the airframe named WHEN it runs 1 plant second THEN it exits 0
    cmd = [sys.executable, "-m", "sitl_plant.cli", "--quiet", "--speed", "10", "--duration", "1",
           "--airframe", name, "--port", str(free_udp_port()), "--remote-port", str(free_udp_port())]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr


def test_sitl_plant_unknown_airframe_is_one_error_line():
    r = subprocess.run([sys.executable, "-m", "sitl_plant.cli", "--airframe", "nosuch", "--quiet"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "bundled: arducopter_quad, sih_quadx, sih_quadx_ekf2, x500" in lines[0]


def test_sweep_texts_cover_the_corners_and_load():
    from sitl_plant.family import sweep_texts

    texts = sweep_texts()
    assert len(texts) == 16 and len(set(texts)) == 16
    lags = {load_airframe(t).motor_tau_up_s for t in texts}
    assert lags == {0.01, 0.1}
    assert {round(1 / load_airframe(t).hover_thrust, 6) for t in texts} == {1.5, 4.0}
    assert all(load_airframe(t).estimate.delay_s == 0.014 for t in texts)
