"""Hold activity: the roll/pitch command std in holds, on known traces, its invariants and a log."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from offboard_fxt.runtime.activity import MIN_HOLD_SAMPLES, hold_activity, hold_activity_from_log
from offboard_fxt.runtime.flightlog import read_log

REAL = Path(__file__).resolve().parents[2] / "docs" / "real-sitl" / "px4-v1.16-sih_heldout_auto_fxt.csv"


def test_each_hold_counts_about_its_own_mean_and_the_holds_pool_by_samples():
    """GIVEN two holds, one of 4 ticks at +-1 deg about a steady 10 deg and one of 8 ticks at
    +-2 deg about -5 deg, with a goto between them at 20 deg swings
    WHEN the activity is computed (min_samples 4)
    THEN the steady tilts and the goto do not count: roll std = sqrt((4 * 1 + 8 * 4) / 12) deg,
    per hold 1 and 2 deg, 2 holds, 12 samples."""
    roll = np.radians([10 + 1, 10 - 1, 10 + 1, 10 - 1, 20, -20, 20] + [-5 + 2, -5 - 2] * 4)
    seg = ["1:hold"] * 4 + ["2:goto"] * 3 + ["3:hold"] * 8
    t = np.arange(roll.size) * 0.1
    a = hold_activity(t, seg, roll, np.zeros(roll.size), min_samples=4)
    assert a.roll_std_deg == pytest.approx(math.sqrt((4 * 1.0 + 8 * 4.0) / 12), rel=1e-12)
    assert a.pitch_std_deg == 0.0
    assert (a.n_holds, a.n_samples) == (2, 12)
    assert [round(h[2], 12) for h in a.per_hold] == [1.0, 2.0]
    assert a.duration_s == pytest.approx(0.3 + 0.7)
    assert a.max_std_deg == a.roll_std_deg


def test_short_holds_nan_ticks_and_the_settle_time_are_left_out():
    """GIVEN a hold shorter than the minimum, a long one with a NaN tick and a 0.5 s transient
    at its start THEN the short hold is ignored, the NaN tick too, and settle_s drops the
    transient; GIVEN no hold THEN NaN figures and nothing counted."""
    t = np.arange(30) * 0.1
    seg = ["hold"] * (MIN_HOLD_SAMPLES - 1) + ["goto"] + ["hold"] * (30 - MIN_HOLD_SAMPLES)
    roll = np.zeros(30)
    roll[MIN_HOLD_SAMPLES: MIN_HOLD_SAMPLES + 5] = 0.3   # the transient: the first 0.5 s
    roll[MIN_HOLD_SAMPLES + 5:] = np.radians([1.0, -1.0] * 10 + [1.0])[: 30 - MIN_HOLD_SAMPLES - 5]
    roll[-3] = math.nan
    a = hold_activity(t, seg, roll, np.zeros(30), settle_s=0.45)
    assert a.n_holds == 1 and a.n_samples == 30 - MIN_HOLD_SAMPLES - 5 - 1
    assert a.roll_std_deg == pytest.approx(1.0, abs=0.06)  # 19 ticks of +-1 deg (one more +1)
    assert hold_activity(t, seg, roll, np.zeros(30)).roll_std_deg > 5.0   # with the transient
    none = hold_activity(t, ["goto"] * 30, roll, roll)
    assert math.isnan(none.roll_std_deg) and none.n_holds == 0 and none.n_samples == 0


def test_bad_input_is_refused_with_a_clear_message():
    with pytest.raises(ValueError, match="differ in length"):
        hold_activity([0.0, 0.1], ["hold"], [0.0, 0.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="settle_s"):
        hold_activity([0.0], ["hold"], [0.0], [0.0], settle_s=-1.0)


_cmd = st.floats(-0.6, 0.6, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["hold", "goto", "helix"]), st.integers(1, 12)), min_size=1,
                max_size=6),
       st.data(), st.floats(-0.3, 0.3), st.floats(0.1, 3.0))
def test_offsets_and_scale_act_as_a_std_should_and_other_segments_never_count(runs, data, offset,
                                                                              scale):
    """Property: adding a constant to every hold's commands leaves the figures unchanged,
    scaling them by k scales the figures by |k|, changing the commands outside the holds
    changes nothing, and the pooled figure lies between the smallest and largest per-hold std."""
    seg = []
    for i, (kind, n) in enumerate(runs):
        seg += [f"{i}:{kind}"] * n
    n = len(seg)
    t = np.arange(n) * 0.05
    roll = np.array(data.draw(st.lists(_cmd, min_size=n, max_size=n)))
    pitch = np.array(data.draw(st.lists(_cmd, min_size=n, max_size=n)))
    base = hold_activity(t, seg, roll, pitch, min_samples=2)
    hold = np.array([s.endswith(":hold") for s in seg])
    shifted = hold_activity(t, seg, roll + offset * hold, pitch - offset * hold, min_samples=2)
    scaled = hold_activity(t, seg, roll * scale, pitch * -scale, min_samples=2)
    other = hold_activity(t, seg, np.where(hold, roll, 0.5), np.where(hold, pitch, -0.5), min_samples=2)
    if base.n_holds == 0:
        assert math.isnan(shifted.roll_std_deg) and math.isnan(other.roll_std_deg)
        return
    assert shifted.roll_std_deg == pytest.approx(base.roll_std_deg, abs=1e-9)
    assert shifted.pitch_std_deg == pytest.approx(base.pitch_std_deg, abs=1e-9)
    assert scaled.roll_std_deg == pytest.approx(scale * base.roll_std_deg, rel=1e-9, abs=1e-12)
    assert scaled.pitch_std_deg == pytest.approx(scale * base.pitch_std_deg, rel=1e-9, abs=1e-12)
    assert (other.roll_std_deg, other.pitch_std_deg) == (base.roll_std_deg, base.pitch_std_deg)
    per = [h[2] for h in base.per_hold]
    assert min(per) - 1e-9 <= base.roll_std_deg <= max(per) + 1e-9


def test_the_real_px4_sih_flight_measures_as_stated():
    """GIVEN the held-out flight of today's loop on real PX4 v1.16 SIH (docs/real-sitl) WHEN its
    holds (1 s after the take-off, 3 s after the goto) are measured THEN roll 4.99 and pitch
    2.83 deg (the figures the README and the plant's fit quote), per hold 4.85 / 5.04 deg roll."""
    _, cols = read_log(REAL)
    a = hold_activity_from_log(cols)
    assert (a.n_holds, a.n_samples) == (2, 120)
    assert a.roll_std_deg == pytest.approx(4.99, abs=0.005)
    assert a.pitch_std_deg == pytest.approx(2.83, abs=0.005)
    assert [round(h[2], 2) for h in a.per_hold] == [4.85, 5.04]
