"""The paper scenario (control-law.md sections 13-16) in continuous mode, against the
reference figures of section 16.

The reference run is a numpy RK4 transcription of the same spec at 1 ms. Case 1 is
deterministic, so the only differences are floating-point order and the disturbance
interpolation: bands of 5 % (settling times, peak torque, which come from the smooth
transient) and 10-20 % (RMSE, energy, chattering of the sign-based laws, whose 1 ms limit
cycle is sensitive to rounding). Case 2 uses a different random realisation of the same
band-limited process than the reference run (same generator spec, not the same samples), so
the noise-driven metrics get 30 % bands while the transient-driven ones keep 5 %.
"""

import math

import pytest

from offboard_fxt.sim.metrics import REQUIRED_KEYS
from offboard_fxt.sim.paper import run_paper

SPEC16 = {
    # case, controller: ts_pos, RMSE_pos, C, max|tau|, E_tau
    (1, "fxt"): (1.11, 3.67e-4, 1.05, 83.7, 539),
    (1, "smc"): (2.24, 3.60e-4, 9.1e3, 146, 5.6e4),
    (1, "ft"): (3.02, 8.23e-4, 1.25e4, 151, 4.5e4),
    (2, "fxt"): (1.11, 9.16e-4, 557, 83.7, 4.9e3),
    (2, "smc"): (2.25, 7.44e-4, 8.2e3, 177, 4.8e4),
    (2, "ft"): (2.95, 1.13e-3, 1.1e4, 183, 4.6e4),
}
BANDS = {
    1: dict(ts=0.05, rmse=0.10, c=0.20, tau=0.05, e=0.10),
    2: dict(ts=0.05, rmse=0.30, c=0.30, tau=0.30, e=0.30),
}


@pytest.fixture(scope="module")
def runs():
    return {(c, n): run_paper(n, c) for c in (1, 2) for n in ("fxt", "smc", "ft")}


@pytest.fixture(scope="module")
def metrics(runs):
    return {k: r.metrics() for k, r in runs.items()}


@pytest.mark.parametrize("key", sorted(SPEC16))
def test_metrics_land_near_the_section_16_reference(metrics, key):
    case, _ = key
    ts, rmse, c, tau, e = SPEC16[key]
    b = BANDS[case]
    m = metrics[key]
    # FT's last 2 cm are crossed slowly (e' ~ 0 near the surface), so where the noise happens to
    # be at that moment moves its settling time: over seeds 1-8 it spans 2.83-3.18 s (the
    # reference's 2.95 s is one draw), while FxT spans 1.096-1.111 s and SMC 2.23-2.28 s.
    ts_band = 0.10 if key == (2, "ft") else b["ts"]
    assert m["settle_time_pos_s"] == pytest.approx(ts, rel=ts_band)
    assert m["rmse_pos_m"] == pytest.approx(rmse, rel=b["rmse"])
    assert m["chatter_index"] == pytest.approx(c, rel=b["c"])
    assert m["max_abs_torque"] == pytest.approx(tau, rel=b["tau"])
    assert m["energy_torque"] == pytest.approx(e, rel=b["e"])


def test_every_metrics_key_is_present_and_the_fxt_bound_is_theorem_6(metrics):
    for key, m in metrics.items():
        assert set(REQUIRED_KEYS) <= set(m)
        if key[1] == "fxt":
            assert m["fixed_time_bound_s"] == pytest.approx(6.16, abs=0.005)
            # AND the measured settling time respects it
            assert m["settle_time_pos_s"] < m["fixed_time_bound_s"]
        else:
            assert m["fixed_time_bound_s"] is None


def test_observer_meets_the_section_14_acceptance_figures(metrics):
    # Case 1: max < 0.025 (5 % of the 0.5 amplitude), RMS < 0.01; case 2: max < 0.2, RMS < 0.05.
    for (case, _), m in metrics.items():
        lim_max, lim_rms = (0.025, 0.01) if case == 1 else (0.2, 0.05)
        assert m["observer_max_err_after_tp"] < lim_max
        assert m["observer_rms_err_after_tp"] < lim_rms
    # AND case 1 is near the reference run's 0.0035 / 0.0018 (same deterministic input, 15 %)
    assert metrics[(1, "fxt")]["observer_max_err_after_tp"] == pytest.approx(0.0035, rel=0.15)
    assert metrics[(1, "fxt")]["observer_rms_err_after_tp"] == pytest.approx(0.0018, rel=0.15)


def test_guards_never_act_in_the_paper_run_and_the_largest_tilt_is_about_17_degrees(metrics):
    m = metrics[(1, "fxt")]
    assert m["guard_active_fraction"] == 0.0
    assert m["max_tilt_cmd_deg"] == pytest.approx(16.7, abs=0.5)
    assert m["min_thrust_n"] > 16.0


def test_fxt_settles_first_and_chatters_three_orders_of_magnitude_less_in_case_1_and_ten_times_less_in_case_2(metrics):
    """GIVEN the paper runs of FxT, SMC and FT THEN FxT settles first, and its chattering index is
    at least 1000x smaller than SMC's and FT's in case 1 and at least 10x smaller in case 2.

    Measured (deterministic for the default seed): case 1 SMC/FxT 8.7e3, FT/FxT 1.2e4 (FxT's
    smooth torque, C = 1.05, against the 1 ms limit cycle of the sign laws); case 2 17.0 and 22.1
    (the band-limited noise, not the law, now drives FxT's torque rate: C = 492). The thresholds
    are the claims themselves: a factor 8.7 below the case-1 measurement (so the 20 % rounding
    sensitivity of the sign laws' C cannot reach it), 1.7 below the case-2 one.
    """
    need = {1: 1e3, 2: 10.0}
    for case in (1, 2):
        f, s, t = (metrics[(case, n)] for n in ("fxt", "smc", "ft"))
        assert f["settle_time_pos_s"] < s["settle_time_pos_s"] < t["settle_time_pos_s"]
        ratios = (s["chatter_index"] / f["chatter_index"], t["chatter_index"] / f["chatter_index"])
        assert min(ratios) > need[case], (case, ratios)


def test_the_case_2_realisation_is_the_same_for_every_controller_and_reproducible(runs):
    d_fxt, d_smc = runs[(2, "fxt")].d, runs[(2, "smc")].d
    assert (d_fxt == d_smc).all()
    # The realisation is rescaled over the run length, so reproduce it with the same duration.
    again = run_paper("smc-tanh", 2)
    assert (again.d == d_fxt).all()
    other = run_paper("smc-tanh", 2, seed=7)
    assert not (other.d == again.d).all()


def test_ablations_show_the_fairness_caveats_of_section_15():
    # GIVEN case 1 runs of the tanh ablations and the singular law (46)
    m = {n: run_paper(n, 1).metrics() for n in ("fxt", "smc-tanh", "fxt-singular")}
    # THEN SMC-tanh chatters as little as FxT (the gap is the smoothing, not the surface):
    # same index within 20 %
    assert m["smc-tanh"]["chatter_index"] == pytest.approx(m["fxt"]["chatter_index"], rel=0.2)
    # AND the singular law spikes to about 1.1e3 N m, more than 10x FxT's peak
    assert m["fxt-singular"]["max_abs_torque"] > 10 * m["fxt"]["max_abs_torque"]
    assert m["fxt-singular"]["max_abs_torque"] == pytest.approx(1.09e3, rel=0.2)
    assert all(math.isfinite(v["rmse_pos_m"]) for v in m.values())
