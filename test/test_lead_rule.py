"""The held-steer lead rule and the monotonicity of first warnings (plain functions)."""

import math

from roll_predictor.plant.oracle import LEAD_LAG, lead_check, monotonicity_violations

NAN = math.nan


def test_a_warning_between_due_and_due_plus_lag_holds():
    check = lead_check("critical", first=2.10, earliest=1.95, due=2.00, reaches=True)
    assert check.ok and check.reason == ""
    assert lead_check("critical", 2.0 + LEAD_LAG, 1.95, 2.0, True).ok


def test_a_warning_after_due_plus_lag_is_late_and_none_is_missing():
    late = lead_check("critical", first=2.30, earliest=1.95, due=2.00, reaches=True)
    assert not late.ok and late.reason == "late by 0.15 s"
    missing = lead_check("caution", first=NAN, earliest=1.0, due=1.1, reaches=True)
    assert not missing.ok and missing.reason == "missing"


def test_a_warning_before_the_held_plant_crosses_within_the_time_is_early():
    early = lead_check("critical", first=1.50, earliest=1.95, due=2.00, reaches=True)
    assert not early.ok and early.reason == "early by 0.45 s"
    never = lead_check("critical", first=1.5, earliest=NAN, due=NAN, reaches=False)
    assert not never.ok and never.reason == "early (not due by then)"
    # within one fork period of the first crossing fork it is not early
    assert lead_check("critical", 1.92, 1.95, 2.0, True, resolution=0.05).ok
    assert not lead_check("critical", 1.92, 1.95, 2.0, True, resolution=0.02).ok


def test_a_run_below_the_limit_needs_no_warning_but_may_have_a_justified_one():
    assert lead_check("critical", NAN, 1.0, 1.1, reaches=False).ok
    assert lead_check("critical", 1.05, 1.0, 1.1, reaches=False).ok
    assert lead_check("critical", NAN, NAN, NAN, reaches=False).ok


def test_monotonicity_pairs_with_tolerance_and_never():
    assert monotonicity_violations([3.0, 2.5, 2.5, 2.0], 0.02) == []
    assert monotonicity_violations([3.0, 3.01, 2.0], 0.02) == []  # within one period
    assert monotonicity_violations([2.0, 2.5, 1.9], 0.02) == [(0, 1)]
    assert monotonicity_violations([NAN, 2.0, NAN], 0.02) == [(1, 2)]  # warned, then never
    assert monotonicity_violations([NAN, NAN, 1.0], 0.02) == []
