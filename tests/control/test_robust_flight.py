"""In-process flights on the airframe family (sitl_plant's x500, PX4 SIH quadx with its reporting
model, ArduCopter-like with its arming delay and spool-up), today's configuration against the
shipped robust one: the failure exists, and the robust loop removes it.

Each flight is 20 s of the shipped helix mission (take-off, hold, entry, helix) at 30 Hz state
samples with case-1 disturbance, about 2-4 s of CPU.
"""

import dataclasses
import pathlib

import numpy as np
import pytest

from offboard_fxt.control.tuning import flight_gains
from tests.control.harness import Impairments, airframe, fly, plan_for

ROOT = pathlib.Path(__file__).resolve().parents[2]
SHIPPED = str(ROOT / "offboard_fxt/examples/missions/paper_helix.yaml")

# Today's configuration: the paper's observer (eps_o 0.005 m/s, no safeguards), the soft FxT set
# shipped before the gain rule, no loop options (instant motors, no prediction, no lift-off gate).
TODAY = dict(
    gains=dict(c1=1.0, c2=1.0, b=0.5, delta=0.3, k1=1.0, k2=1.0, br=0.5, k3=0.3, eps=0.2),
    observer=dict(tp_s=2.0, p=0.5, eps_o=0.005, gamma=200.0, mu=0.001, k0=0.0),
    loop={},
)


def _today(frame):
    """Today's configuration on ``frame``, with today's thrust floor: PX4's 0.12 normalized on
    every airframe (the floor is now 0.2 of the weight: 0.072 on the ArduCopter-like quad)."""
    floor_n = 0.12 / frame.hover_thrust * frame.mass_kg * frame.g_m_s2
    return dict(TODAY, vehicle={"thrust_min_n": floor_n})


def _robust(frame, attitude_tau_s):
    lag = 0.5 * (frame.motor_tau_up_s + frame.motor_tau_down_s)
    noise = max(0.02, float(np.max(frame.estimate.vel_noise_std_m_s))) if frame.estimate else 0.02
    fg = flight_gains(lag, attitude_tau_s, velocity_noise_m_s=noise)
    return dict(gains=dataclasses.asdict(fg.gains), observer=dataclasses.asdict(fg.observer),
                loop=dict(thrust_lag=True, predict=True, takeoff_gate=True, velocity="fused",
                          feedforward_lead=True, tilt_decouple=True))


def _fly(frame, cfg, imp=None, duration_s=20.0, **kw):
    return fly(plan_for(SHIPPED, frame, **cfg), frame, imp or Impairments(), duration_s=duration_s,
               **kw)["metrics"]


def test_todays_configuration_limit_cycles_on_px4_sih_quadx():
    """GIVEN PX4 SIH's quadx (50 ms motors, 0.021 m/s velocity noise, 14 ms estimate delay) and
    today's configuration WHEN it flies the helix THEN the thrust limit-cycles as on the real
    PX4 SIH (issue measurements: 3.1-3.3 Hz bang-bang, 21-38 % saturated): dominant thrust peak
    in 2.5-3.5 Hz more than 10 dB over its neighbourhood and more than 10 % saturated ticks."""
    m = _fly(airframe("sih_quadx"), _today(airframe("sih_quadx")))
    assert 2.5 <= m["thrust_peak_hz"] <= 3.5
    assert m["thrust_peak_db"] > 10.0
    assert m["sat_frac"] > 0.10


def test_the_shipped_robust_configuration_flies_px4_sih_quadx_without_the_cycle():
    """GIVEN the same vehicle WHEN the shipped loop flies it (gains from flight_gains, observer
    safeguards, thrust lag, prediction, lift-off gate, fused velocity, disturbance lead) THEN
    under 1 % of ticks saturate, the thrust std during tracking is under 5 % of hover and no
    thrust peak above 1 Hz stands 10 dB over its neighbourhood."""
    m = _fly(airframe("sih_quadx"), _robust(airframe("sih_quadx"), 0.175))
    assert m["sat_frac"] < 0.01
    assert m["thrust_std_frac"] < 0.05
    assert m["thrust_peak_db"] < 10.0
    # measured 15-17 mm over seeds 1-3 (17-19 mm with a 0.5 s bias time constant, 21-23 mm
    # without the disturbance lead, 44-49 mm with the raw velocity, whose bias against the
    # position holds an offset): what is left is the estimate's own position wander (0.25 m std
    # over 30 s), followed a surface time constant late; 22 mm is the worst seed + 30 % for
    # other noise draws
    assert m["rmse_tracking_m"] < 0.022


def test_arducopter_take_off_overshoot_comes_from_the_arming_delay_and_the_gate_removes_it():
    """GIVEN the ArduCopter-like quad (2 s arming delay + 0.5 s spool-up: thrust ignored)
    WHEN today's loop starts the reference and the observer at arming THEN the take-off
    overshoots by more than 0.15 m (the observer winds up on the ground reaction);
    WITH the lift-off gate (ground thrust ramp, reference and observer from lift-off) THEN the
    overshoot is under 0.15 m (the issue's target)."""
    fr = airframe("arducopter_quad")
    assert _fly(fr, _today(fr), duration_s=9.0)["takeoff_overshoot_m"] > 0.15
    assert _fly(fr, _robust(fr, 0.22), duration_s=9.0)["takeoff_overshoot_m"] < 0.15


def test_saturated_start_one_metre_off_keeps_khat_under_its_bound_and_settles():
    """GIVEN PX4 SIH's quadx starting 1.04 m from the reference (0.6 m on each axis), a start
    that saturates WHEN the shipped loop flies THEN khat never exceeds k_max and the error
    after take-off settles (RMSE of the helix under 0.1 m)."""
    fr = airframe("sih_quadx")
    cfg = _robust(fr, 0.175)
    m = _fly(fr, cfg, initial_offset_m=(0.6, -0.6, 0.6))
    assert m["khat_max"] <= cfg["observer"]["k_max"] + 1e-9
    assert m["rmse_tracking_m"] < 0.1


@pytest.mark.parametrize("name", ["x500"])
def test_the_robust_loop_keeps_x500_at_the_centimetre(name):
    """GIVEN the bundled x500 (no reporting model) WHEN the shipped loop flies THEN tracking RMSE
    stays at the centimetre, as today's (measured 8-9 mm both)."""
    fr = airframe(name)
    m = _fly(fr, _robust(fr, 0.16))
    assert m["rmse_tracking_m"] < 0.015
    assert m["sat_frac"] == 0.0


def test_link_latency_costs_at_most_twice_the_unimpaired_rmse_with_delay_compensation():
    """GIVEN the x500 and a link with 20 ms of state delay, 20 ms of setpoint delay and 2 % loss
    each way WHEN today's loop flies THEN its RMSE grows more than 2x (it limit-cycles: the
    README's 5.9x over MAVLink); WHEN the shipped loop flies (the state predicted over its age
    plus the transport delay) THEN the RMSE is at most 2x the unimpaired one."""
    fr = airframe("x500")
    lat = Impairments(state_delay_s=0.02, setpoint_delay_s=0.02, loss=0.02)
    today = _fly(fr, _today(fr), lat)["rmse_tracking_m"] / _fly(fr, _today(fr))["rmse_tracking_m"]
    cfg = _robust(fr, 0.16)
    robust = _fly(fr, cfg, lat)["rmse_tracking_m"] / _fly(fr, cfg)["rmse_tracking_m"]
    assert today > 2.0
    assert robust <= 2.0


def test_the_harness_flight_ends_at_the_runtimes_touchdown_decision():
    """GIVEN the shipped helix flown to its end on the x500 WHEN the land segment's descent (which
    goes on below the estimated ground until the real one stops it) meets the ground THEN the
    flight ends on the runtime's touchdown decision, with the vehicle on the ground and its last
    logged error still that of the descent (under 5 cm: the reference had not run on below the
    vehicle; ending after 0.5 s of contact instead left 0.25 m there, which the RMSE after
    take-off carried: 16.6 against 6.3 mm)."""
    fr = airframe("x500")
    r = fly(plan_for(SHIPPED, fr, **_robust(fr, 0.16)), fr, Impairments())
    rec = r["rec"]
    assert r["ended"] == "touchdown"
    assert rec["pos"][-1][2] < 0.05
    assert rec["err"][-1] < 0.05
    assert r["metrics"]["rmse_after_takeoff_m"] < 0.010
