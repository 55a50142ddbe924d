"""Warning levels, hysteresis and hold time on message time."""

from dataclasses import dataclass

import numpy as np
import pytest

from roll_predictor.prediction.warning import CAUTION, CRITICAL, NONE, WarningConfig, WarningLogic

CFG = WarningConfig(caution_time=2.0, critical_time=1.0, caution_probability=0.5,
                    critical_probability=0.9, time_hysteresis=0.3,
                    probability_hysteresis=0.1, hold_time=1.0)


@dataclass
class Risk:
    """A risk whose probability is all near (``probability_within`` any time: the whole)."""

    time_to_rollover: float | None = None
    exceedance_probability: float = 0.0
    probability_soon: float | None = None  # probability within the critical time, if less

    def probability_within(self, ahead: float) -> float:
        soon = self.probability_soon
        return self.exceedance_probability if soon is None else soon


def _run(logic, samples, dt=0.01, t0=0.0):
    return [logic.update(t0 + i * dt, s) for i, s in enumerate(samples)]


def test_levels_from_time_to_rollover_and_probability():
    cases = [(Risk(None, 0.0), NONE), (Risk(2.5, 0.0), NONE), (Risk(1.9, 0.0), CAUTION),
             (Risk(0.9, 0.0), CRITICAL), (Risk(0.0, 0.0), CRITICAL), (Risk(None, 0.6), CAUTION),
             (Risk(None, 0.95), CRITICAL), (Risk(1.5, 0.95), CRITICAL), (None, NONE)]
    for risk, level in cases:
        assert WarningLogic(CFG).update(0.0, risk) == level, risk


def test_raise_is_immediate_and_skips_levels():
    logic = WarningLogic(CFG)
    assert logic.update(0.0, Risk()) == NONE
    assert logic.update(0.01, Risk(0.5)) == CRITICAL


def test_hold_time_before_dropping():
    logic = WarningLogic(CFG)
    logic.update(0.0, Risk(0.5))
    levels = _run(logic, [Risk()] * 300, t0=0.01)
    times = 0.01 + 0.01 * np.arange(300)
    dropped = times[np.array(levels) == NONE]
    # Critical raised at 0 (caution too): both stay for the hold time, then drop together.
    assert np.all(np.array(levels)[times < 1.0 - 1e-9] == CRITICAL)
    assert dropped[0] == pytest.approx(1.0)


def test_drop_in_steps_critical_then_caution():
    logic = WarningLogic(CFG)
    logic.update(0.0, Risk(0.5))
    # Risk eases into the caution band: critical is released after the hold time only.
    levels = _run(logic, [Risk(1.8)] * 200 + [Risk()] * 200, t0=0.01)
    times = 0.01 + 0.01 * np.arange(400)
    levels = np.array(levels)
    assert np.all(levels[times < 0.999] == CRITICAL)
    assert np.all(levels[(times > 1.001) & (times < 2.0)] == CAUTION)
    first_none = times[levels == NONE][0]
    assert first_none == pytest.approx(2.0 + 1.0, abs=0.011)  # caution kept until 2.0, + hold


def test_hysteresis_keeps_level_in_the_band():
    logic = WarningLogic(CFG)
    logic.update(0.0, Risk(1.9))  # caution
    # 2.2 s is above the raise threshold (2.0) but within the hysteresis band (2.3).
    levels = _run(logic, [Risk(2.2)] * 500, t0=0.01)
    assert set(levels) == {CAUTION}
    # Probability band: 0.45 keeps caution (0.5 - 0.1), does not raise it from none.
    assert WarningLogic(CFG).update(0.0, Risk(None, 0.45)) == NONE
    logic = WarningLogic(CFG)
    logic.update(0.0, Risk(None, 0.55))
    assert set(_run(logic, [Risk(None, 0.45)] * 500, t0=0.01)) == {CAUTION}


def test_band_does_not_raise_from_a_lower_level():
    logic = WarningLogic(CFG)
    logic.update(0.0, Risk(1.9))
    assert set(_run(logic, [Risk(1.2)] * 300, t0=0.01)) == {CAUTION}  # 1.2 < 1.3 band


def test_no_chatter_on_noisy_signal_around_threshold():
    rng = np.random.default_rng(0)
    logic = WarningLogic(CFG)
    ttr = 2.0 + 0.15 * rng.standard_normal(3000)  # 30 s at 100 Hz around the caution limit
    levels = np.array(_run(logic, [Risk(float(v)) for v in ttr]))
    changes = np.count_nonzero(np.diff(levels))
    assert changes <= 1  # raised once, never released while the noise stays in the band
    # Without hysteresis and hold the same signal toggles hundreds of times.
    raw = WarningLogic(WarningConfig(time_hysteresis=0.0, hold_time=0.0, caution_time=2.0,
                                     critical_time=1.0))
    raw_levels = np.array(_run(raw, [Risk(float(v)) for v in ttr]))
    assert np.count_nonzero(np.diff(raw_levels)) > 100


def test_minimum_hold_after_a_single_spike():
    logic = WarningLogic(CFG)
    levels = np.array(_run(logic, [Risk()] * 10 + [Risk(0.1)] + [Risk()] * 300))
    on = np.flatnonzero(levels == CRITICAL)
    assert on[0] == 10 and len(on) == 100  # exactly hold_time at 100 Hz


def test_time_base_is_the_given_message_time():
    # Calls made in a tight loop (microseconds of wall time) follow the given stamps.
    logic = WarningLogic(CFG)
    logic.update(100.0, Risk(0.5))
    assert logic.update(100.5, Risk()) == CRITICAL
    assert logic.update(100.99, Risk()) == CRITICAL
    assert logic.update(101.0, Risk()) == NONE
    # A slow replay (stamps 1 ms apart) keeps critical for 1000 calls.
    logic = WarningLogic(CFG)
    levels = _run(logic, [Risk(0.5)] + [Risk()] * 1100, dt=0.001)
    assert levels.count(CRITICAL) == 1000


def test_backward_jump_resets_small_step_back_does_not():
    logic = WarningLogic(CFG)
    logic.update(50.0, Risk(0.5))
    assert logic.update(49.99, Risk()) == CRITICAL  # small step back: still held
    assert logic.update(10.0, Risk()) == NONE  # bag looped: reset
    logic.update(10.0, Risk(0.5))
    logic.reset()
    assert logic.level == NONE and logic.update(10.01, Risk()) == NONE


def test_non_finite_time_raises():
    with pytest.raises(ValueError, match="message time"):
        WarningLogic(CFG).update(float("nan"), Risk())


@pytest.mark.parametrize("field, value", [
    ("caution_time", -1.0), ("critical_time", float("inf")), ("caution_probability", 1.5),
    ("critical_probability", -0.1), ("time_hysteresis", -0.1), ("hold_time", -1.0),
    ("probability_hysteresis", "x"),
])
def test_config_validation(field, value):
    with pytest.raises(ValueError, match=f"warning.{field}"):
        WarningConfig(**{field: value})


def test_config_ordering():
    with pytest.raises(ValueError, match="critical_time"):
        WarningConfig(caution_time=1.0, critical_time=2.0)
    with pytest.raises(ValueError, match="critical_probability"):
        WarningConfig(caution_probability=0.8, critical_probability=0.5)


def test_probability_one_disables():
    cfg = WarningConfig(caution_probability=1.0, critical_probability=1.0)
    assert WarningLogic(cfg).update(0.0, Risk(None, 1.0)) == NONE


def test_critical_means_soon_a_probable_crossing_far_ahead_is_caution():
    # Crossing probable within the horizon (p = 0.99) but 2.6 s away, unlikely within 1 s.
    far = Risk(2.6, 0.99, probability_soon=0.2)
    assert WarningLogic(CFG).update(0.0, far) == CAUTION
    assert WarningLogic(CFG).update(0.0, Risk(2.6, 0.99, probability_soon=0.95)) == CRITICAL
