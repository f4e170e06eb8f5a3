import numpy as np
import pytest

from toolkit.eval.metrics import (
    FAILURES,
    exit_face,
    failure,
    failure_counts,
    iqm_with_ci,
    spl,
    summarize,
    wilson_interval,
)


@pytest.mark.parametrize(
    "k, n, lo, hi",
    [
        (8, 10, 0.4902, 0.9433),
        (0, 10, 0.0, 0.2775),
        (10, 10, 0.7225, 1.0),
        (50, 100, 0.4038, 0.5962),
    ],
)
def test_wilson_against_known_values(k, n, lo, hi):
    a, b = wilson_interval(k, n)
    assert a == pytest.approx(lo, abs=1e-4) and b == pytest.approx(hi, abs=1e-4)


def test_spl_by_hand():
    # success with a detour, success shorter than the reference, a failure, an unsolvable reference
    assert spl(
        [True, True, False, True], [12.0, 9.0, 3.0, 5.0], [10.0, 10.0, 10.0, 0.0]
    ) == pytest.approx((10 / 12 + 1.0 + 0 + 0) / 4)
    assert spl([], [], []) == 0.0


def test_summary_fields():
    rows = [
        {
            "success": True,
            "collision": False,
            "timeout": False,
            "path_length": 10.0,
            "expert_path_length": 10.0,
            "min_clearance": 0.5,
            "return": 3.0,
        },
        {
            "success": False,
            "collision": True,
            "out_of_bounds": True,
            "timeout": False,
            "path_length": 4.0,
            "expert_path_length": 10.0,
            "min_clearance": -0.1,
            "return": -1.0,
        },
    ]
    s = summarize(rows)
    assert s["episodes"] == 2 and s["success_rate"] == 0.5 and s["collision_rate"] == 0.5
    assert s["timeout_rate"] == 0.0 and s["spl"] == 0.5
    assert s["success_ci"] == list(wilson_interval(1, 2))
    assert s["mean_min_clearance"] == pytest.approx(0.2)
    assert s["out_of_bounds_rate"] == 0.5  # a row written before the key counts as False
    assert "failures" not in s  # nor do rows written before eval sorted failures get counts
    rows[0]["failure"], rows[1]["failure"] = None, "ceiling"
    assert summarize(rows)["failures"] == {"ceiling": 1}


LO, HI = (-10.0, -6.0, 0.2), (10.0, 6.0, 5.0)


def _record(success=False, collision=True, oob=True):
    return {"success": success, "collision": collision, "out_of_bounds": oob}


@pytest.mark.parametrize(
    ("record", "end", "kind"),
    [
        (_record(success=True, collision=False, oob=False), (9.5, 0, 2), None),
        (_record(collision=False, oob=False), (0, 0, 2), "timeout"),
        (_record(oob=False), (0, 0, 4.99), "obstacle"),  # hit something just under the ceiling
        (_record(), (-3, 1, 5.02), "ceiling"),
        (_record(), (-3, 1, 0.18), "floor"),
        (_record(), (-3, 6.03, 2), "sides"),
        (_record(), (-3, -6.01, 2), "sides"),
        (_record(), (10.02, 1, 2), "far end"),
        (_record(), (-10.01, 1, 2), "start end"),
        # out through the ceiling 0.02 m from a side: the bound it is beyond, not the nearest
        (_record(), (0, 5.99, 5.03), "ceiling"),
    ],
)
def test_failure_names_how_a_flight_ended(record, end, kind):
    assert failure(record, end, LO, HI) == kind


def test_exit_face_of_a_record_that_stopped_inside_is_the_nearest_bound():
    assert exit_face((0, 0, 4.9), LO, HI) == "ceiling"
    assert exit_face((9.8, 0, 2), LO, HI) == "far end"


def test_failure_counts_keep_the_order_of_failures_and_leave_out_kinds_with_none():
    kinds = ["timeout", None, "obstacle", "sides", "obstacle"]
    got = failure_counts([{"failure": k} for k in kinds])
    assert list(got.items()) == [("obstacle", 2), ("sides", 1), ("timeout", 1)]
    assert set(got) <= set(FAILURES)


def test_iqm_with_bootstrap_ci():
    scores = np.array([[0.0, 0.5, 0.5, 1.0]])
    iqm, (lo, hi) = iqm_with_ci(scores, reps=500)
    assert iqm == pytest.approx(0.5)
    assert lo <= iqm <= hi


def test_iqm_ci_is_seeded_and_leaves_the_global_rng_alone():
    scores = np.random.default_rng(0).random((3, 5))  # several runs: resamples differ
    np.random.seed(123)  # noqa: NPY002
    before = np.random.get_state()[1].copy()  # noqa: NPY002
    first = iqm_with_ci(scores, reps=500)
    assert (np.random.get_state()[1] == before).all()  # noqa: NPY002
    np.random.random()  # noqa: NPY002 (the global stream moves on; the interval must not)
    assert iqm_with_ci(scores, reps=500) == first
    assert iqm_with_ci(scores, reps=500, seed=1) != first
