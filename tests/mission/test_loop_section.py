"""The mission fields of the robust loop: the ``loop`` section, the vehicle's lag and noise, the
observer's safeguards; defaults are the paper's loop, errors name the field, and ``mission
check`` reports the Theorem-6 bound and the rules the gains must meet."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap

import pytest

from offboard_fxt.control.config import LoopOptions, ObserverParams
from offboard_fxt.control.vehicle import LOOP_FIELDS
from offboard_fxt.errors import ConfigError
from offboard_fxt.mission import parse_mission_text
from offboard_fxt.runtime.plan import plan_from_mission

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SEGMENTS = "segments:\n  - {type: takeoff, height_m: 1.0}\n  - {type: hold, duration_s: 1.0}\n"


def _parse(text: str):
    return parse_mission_text(textwrap.dedent(text) + SEGMENTS, "m.yaml", base_dir=ROOT)


def test_without_a_loop_section_the_mission_flies_the_papers_loop():
    """GIVEN no loop section and no safeguards WHEN loaded THEN the loop is ideal and the
    observer is the paper's (today's behaviour stays selectable by leaving them out)."""
    m = _parse("vehicle: {mass_kg: 2.0, hover_thrust: 0.6}\n")
    assert m.loop.ideal and m.loop.options == LoopOptions()
    assert not m.observer.robust
    plan = plan_from_mission(m)
    assert plan.step.liftoff is None
    assert plan.make_controller().loop.ideal


def test_loop_section_and_vehicle_fields_reach_the_controller():
    """GIVEN a loop section with the thrust lag, prediction, rate limits and the gate
    WHEN the plan is built THEN the controller gets the vehicle's lag and attitude time constant,
    the rate limits in SI units, and the step gets the lift-off gate and the delay."""
    m = _parse("""\
        vehicle: {mass_kg: 2.0, hover_thrust: 0.6, thrust_lag_s: 0.05, attitude_tau_s: 0.2,
                  velocity_noise_m_s: 0.02}
        observer: {eps_o: 0.05, sigma_dead_m_s: 0.04, k_max: 3.0, dhat_max_m_s2: 4.0,
                   freeze_when_saturated: true}
        loop: {thrust_lag: true, predict: true, setpoint_delay_s: 0.01, thrust_rate_max: 4.0,
               tilt_rate_max_deg_s: 90, velocity: fused, takeoff_gate: true, takeoff_ramp_s: 1.5,
               takeoff_tilt_max_deg: 2.0, tilt_decouple: true}
        """)
    plan = plan_from_mission(m)
    opts = plan.make_controller().loop
    assert opts.thrust_lag_s == 0.05 and opts.attitude_tau_s == 0.2 and opts.predict
    assert opts.tilt_decouple and not _parse("loop: {predict: true}\n").loop.options.tilt_decouple
    assert opts.thrust_rate_max == 4.0 and opts.tilt_rate_max_rad_s == pytest.approx(math.pi / 2)
    assert opts.velocity == "fused"
    assert plan.step.liftoff.thrust_ramp_s == 1.5 and plan.step.transport_delay_s == 0.01
    assert plan.step.liftoff.ground_tilt_max_deg == 2.0
    assert m.observer == ObserverParams(eps_o=0.05, sigma_dead_m_s=0.04, k_max=3.0,
                                        dhat_max_m_s2=4.0, freeze_when_saturated=True)


def test_the_airframe_file_gives_the_thrust_lag_and_the_velocity_noise():
    """GIVEN vehicle.airframe sih_quadx (50 ms motors, 0.021 m/s reported velocity noise)
    THEN the vehicle section reads both from it; GIVEN sih_quadx_ekf2 (EKF2's noise against
    SIH's truth, 0.023 m/s and 0.0031 m) THEN those and the same lag."""
    m = _parse("vehicle: {airframe: sih_quadx}\n")
    assert m.vehicle.thrust_lag_s == pytest.approx(0.05)
    assert m.vehicle.velocity_noise_m_s == pytest.approx(0.021)
    e = _parse("vehicle: {airframe: sih_quadx_ekf2}\n")
    assert e.vehicle.thrust_lag_s == pytest.approx(0.05)
    assert e.vehicle.velocity_noise_m_s == pytest.approx(0.023)
    assert e.vehicle.position_noise_m == pytest.approx(0.0031)


@pytest.mark.parametrize("text, field", [
    ("loop: {predict: 1}\n", "loop.predict"),
    ("loop: {velocity: kalman}\n", "loop.velocity"),
    ("loop: {thrust_rate_max: 0}\n", "loop.thrust_rate_max"),
    ("loop: {takeoff_gate: yes please}\n", "loop.takeoff_gate"),
    ("loop: {tilt_decouple: 2}\n", "loop.tilt_decouple"),
    ("loop: {takeoff_tilt_max_deg: 20}\n", "loop.takeoff_tilt_max_deg"),
    ("loop: {takeoff_tilt_max_deg: -1}\n", "loop.takeoff_tilt_max_deg"),
    ("observer: {freeze_when_saturated: 1}\n", "observer.freeze_when_saturated"),
    ("observer: {sigma_dead_m_s: -0.1}\n", "observer.sigma_dead_m_s"),
    ("vehicle: {thrust_lag_s: 2.0}\n", "vehicle.thrust_lag_s"),
])
def test_a_bad_loop_or_safeguard_value_is_one_line_naming_the_field(text, field):
    with pytest.raises(ConfigError) as exc:
        _parse(text)
    assert field in str(exc.value)


def test_mission_check_prints_the_bound_and_warns_on_the_rules(tmp_path):
    """GIVEN the paper's gains and observer on a 50 ms-motor vehicle with 0.02 m/s velocity
    noise WHEN `mission check` runs THEN it prints the Theorem-6 bound (6.16 s for the paper's
    position gains) and warns about the local gain and eps_o; the shipped helix passes both."""
    path = tmp_path / "m.yaml"
    path.write_text("vehicle: {mass_kg: 1.0, hover_thrust: 0.49, thrust_lag_s: 0.05, "
                    "attitude_tau_s: 0.19, velocity_noise_m_s: 0.02}\n" + SEGMENTS)
    env = dict(os.environ, PYTHONPATH=ROOT)
    r = subprocess.run([sys.executable, "-m", "offboard_fxt.cli", "mission", "check", str(path)],
                       capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "Theorem-6 bound (ideal, per channel) for these gains: 6.16 s" in r.stdout
    assert "local gain near e = 0" in r.stderr and "limit cycle" in r.stderr
    assert "eps_o 0.005 m/s is below the vehicle's velocity noise 0.02 m/s" in r.stderr
    shipped = os.path.join(ROOT, "offboard_fxt", "examples", "missions", "paper_helix.yaml")
    r = subprocess.run([sys.executable, "-m", "offboard_fxt.cli", "mission", "check", shipped],
                       capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0 and "warning" not in r.stderr, r.stderr


def test_velocity_auto_takes_the_rules_path_for_the_vehicles_noise():
    """GIVEN loop.velocity auto WHEN the vehicle's position noise is at most 0.3 s times its
    velocity noise (PX4 SIH: 0.0031 m, 0.023 m/s) THEN the loop fuses with the 0.3 s bias time;
    WHEN it is larger (0.01 m, 0.02 m/s: white position noise) THEN the velocity is taken as is;
    a velocity_fuse_tau_s the file states is kept; without noise figures it fuses."""
    sih = _parse("vehicle: {airframe: sih_quadx_ekf2}\nloop: {velocity: auto}\n")
    assert sih.loop.velocity_auto and sih.loop.options.velocity == "fused"
    assert sih.loop.options.velocity_fuse_tau_s == 0.3
    noisy = _parse("vehicle: {mass_kg: 1.0, hover_thrust: 0.5, velocity_noise_m_s: 0.02, "
                   "position_noise_m: 0.01}\nloop: {velocity: auto}\n")
    assert noisy.loop.options.velocity == "raw"
    kept = _parse("vehicle: {airframe: sih_quadx_ekf2}\nloop: {velocity: auto, velocity_fuse_tau_s: 0.5}\n")
    assert (kept.loop.options.velocity, kept.loop.options.velocity_fuse_tau_s) == ("fused", 0.5)
    bare = _parse("vehicle: {mass_kg: 1.0, hover_thrust: 0.5}\nloop: {velocity: auto}\n")
    assert bare.loop.options.velocity == "fused"
    assert plan_from_mission(noisy).make_controller().loop.velocity == "raw"
    with pytest.raises(ConfigError, match="loop.velocity"):
        _parse("vehicle: {mass_kg: 1.0, hover_thrust: 0.5}\nloop: {velocity: smooth}\n")


def test_gains_auto_keep_the_lag_pole_and_report_the_activity_the_noise_predicts():
    """GIVEN the bundled sih_quadx_ekf2 vehicle with gains: auto and no activity budget WHEN loaded
    THEN the pole stays where the lags put it (alpha 0.55: the budget is opt-in), the derived
    gains record the noise figures and the hold activity they predict there (5.5 deg:
    0.0252 m/s effective x (25.3 + 353 x 0.55)), and mission check prints them."""
    m = _parse("vehicle: {airframe: sih_quadx_ekf2}\ncontroller: {name: fxt, gains: auto}\nobserver: auto\n")
    d = m.controller.derived
    assert (d.velocity_noise_m_s, d.position_noise_m) == (0.023, 0.0031)
    assert m.loop.tilt_activity_max_deg is None
    assert d.alpha == 0.55 and d.omega_rad_s == pytest.approx(0.55 / 0.225)
    assert d.activity_deg == pytest.approx(math.hypot(0.023, 0.0031 / 0.3) * (25.3 + 353 * 0.55))
    text = d.describe()
    assert "alpha 0.550" in text and "hold tilt activity 5.5 deg" in text and "fused" in text


def test_an_activity_budget_lowers_the_pole_to_it_and_check_says_so():
    """GIVEN the same vehicle with loop.tilt_activity_max_deg 3 WHEN loaded THEN the pole factor
    is the one the noise allows for 3 deg (0.265) and check prints it."""
    m = _parse("vehicle: {airframe: sih_quadx_ekf2}\ncontroller: {name: fxt, gains: auto}\nobserver: auto\n"
               "loop: {tilt_activity_max_deg: 3.0}\n")
    d = m.controller.derived
    assert m.loop.tilt_activity_max_deg == 3.0
    assert d.alpha == pytest.approx(0.2654, abs=1e-4) and d.activity_deg == pytest.approx(3.0)
    assert d.omega_rad_s == pytest.approx(d.alpha / 0.225)
    text = d.describe()
    assert "alpha 0.265" in text and "hold tilt activity 3.0 deg" in text


def test_the_activity_budgets_limits_are_its_stated_values():
    """GIVEN loop.tilt_activity_max_deg at its limits THEN (0, 45] deg is accepted and each
    bad value is one error naming the field."""
    spec = next(s for s in LOOP_FIELDS if s.name == "tilt_activity_max_deg")
    assert (spec.default, spec.exclusive_minimum, spec.maximum) == (None, 0.0, 45.0)
    assert _parse("loop: {tilt_activity_max_deg: 45.0}\n").loop.tilt_activity_max_deg == 45.0
    for bad in ("0.0", "-1.0", "45.1", ".nan", "yes"):
        with pytest.raises(ConfigError, match="loop.tilt_activity_max_deg"):
            _parse(f"loop: {{tilt_activity_max_deg: {bad}}}\n")
