"""Rollover warning levels from predictions, with hysteresis and a minimum hold time.

Levels: 0 none, 1 caution, 2 critical. A level's *raise* condition is met when the predicted
time to rollover is at most that level's time threshold or the exceedance probability is at
least its probability threshold. Critical means soon: its probability is that of a crossing
within its time threshold (:meth:`prediction.Prediction.probability_within`), whereas caution
may use the whole horizon. Its *keep* condition is the same with the thresholds relaxed by
the hysteresis (time threshold + ``time_hysteresis``, probability threshold -
``probability_hysteresis``). A level is entered immediately when its raise condition is met and
is left only after its keep condition has been false for ``hold_time`` seconds without a break,
so a level lasts at least ``hold_time`` and a risk signal hovering around a threshold does not
make the level chatter.

Time is the message time ``t`` [s] given to :meth:`WarningLogic.update`, never the wall clock,
so replaying a bag at any rate gives the same levels. A step back in time larger than
``backward_jump`` (a looping bag) resets the logic first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..ranges import check_settings, setting

NONE, CAUTION, CRITICAL = 0, 1, 2
#: Published level while the node cannot tell (inputs missing, stale or rejected, the filter
#: restarting): never to be read as "none". Above critical, so that a consumer that acts on
#: ``level >= CAUTION`` fails safe. The warning logic itself never returns it.
UNAVAILABLE = 3
LEVEL_NAMES: tuple[str, ...] = ("none", "caution", "critical", "unavailable")


class Risk(Protocol):
    """What the warning logic reads from a prediction (see :class:`prediction.Prediction`)."""

    time_to_rollover: float | None
    exceedance_probability: float

    def probability_within(self, ahead: float) -> float:
        """Exceedance probability over the next ``ahead`` seconds."""


@dataclass(frozen=True)
class WarningConfig:
    """Thresholds of the warning levels (parameters ``warning.*``)."""

    PREFIX = "warning"

    caution_time: float = setting(
        "caution when the time to rollover is <= this", "s", 0.0, 20.0, default=2.0)
    critical_time: float = setting(
        "critical when the time to rollover is <= this", "s", 0.0, 20.0, default=1.2)
    caution_probability: float = setting(
        "caution when the exceedance probability is >= this (1 disables)", "", 0.0, 1.0,
        default=0.8)
    critical_probability: float = setting(
        "critical when the probability of a crossing within critical_time is >= this "
        "(1 disables)", "", 0.0, 1.0,
        default=0.95)
    time_hysteresis: float = setting(
        "a level is kept while the time to rollover is <= its threshold plus this", "s", 0.0, 10.0,
        default=0.3)
    probability_hysteresis: float = setting(
        "a level is kept while the probability is >= its threshold minus this", "", 0.0, 1.0,
        default=0.1)
    hold_time: float = setting(
        "a level drops only after its keep condition was false this long", "s", 0.0, 60.0,
        default=1.0)

    def __post_init__(self) -> None:
        """Validate ranges and ordering; ``ValueError`` names the field."""
        check_settings(self)
        if self.critical_time > self.caution_time:
            raise ValueError(f"warning.critical_time = {self.critical_time} s must not exceed "
                             f"warning.caution_time = {self.caution_time} s")
        if self.critical_probability < self.caution_probability:
            raise ValueError(f"warning.critical_probability = {self.critical_probability} must "
                             f"be >= warning.caution_probability = {self.caution_probability}")

    def thresholds(self, level: int) -> tuple[float, float]:
        """(time [s], probability) thresholds that raise ``level`` (1 or 2)."""
        if level == CRITICAL:
            return self.critical_time, self.critical_probability
        return self.caution_time, self.caution_probability


def exceeds(risk: Risk | None, time_threshold: float, probability_threshold: float,
            soon: bool = False) -> bool:
    """Whether ``risk`` meets a (time, probability) threshold pair; None is no risk.

    ``soon``: the probability is that of a crossing within ``time_threshold`` (else within
    the whole horizon). A probability threshold of 1 or more never triggers on its own
    (disabled).
    """
    if risk is None:
        return False
    ttr = risk.time_to_rollover
    if ttr is not None and ttr <= time_threshold:
        return True
    if probability_threshold >= 1.0 or not risk.exceedance_probability >= probability_threshold:
        return False  # no step of the horizon reaches it, nor one soon (a subset of them)
    probability = (risk.probability_within(time_threshold) if soon
                   else risk.exceedance_probability)
    return probability >= probability_threshold


class WarningLogic:
    """Warning level state machine; feed it one prediction per filter step.

    ``backward_jump`` [s]: a step back in message time larger than this resets the logic.
    """

    def __init__(self, config: WarningConfig = WarningConfig(), backward_jump: float = 1.0
                 ) -> None:
        self.config = config
        self.backward_jump = float(backward_jump)
        self.level = NONE
        self._last_t = math.nan
        self._last_kept: dict[int, float] = {}
        # per level (caution, critical): (its level, raise thresholds, keep thresholds, soon)
        self._levels = tuple(
            (level, config.thresholds(level),
             (config.thresholds(level)[0] + config.time_hysteresis,
              config.thresholds(level)[1] - config.probability_hysteresis), level == CRITICAL)
            for level in (CAUTION, CRITICAL))

    def reset(self) -> None:
        """Back to level 0 with no history."""
        self.level = NONE
        self._last_t = math.nan
        self._last_kept = {}

    def raise_condition(self, level: int, risk: Risk | None) -> bool:
        """Whether ``risk`` alone justifies entering ``level``."""
        _, raising, _, soon = self._levels[level - CAUTION]
        return exceeds(risk, *raising, soon=soon)

    def keep_condition(self, level: int, risk: Risk | None) -> bool:
        """Whether ``risk`` justifies staying at ``level`` (hysteresis-relaxed thresholds)."""
        _, _, keeping, soon = self._levels[level - CAUTION]
        return exceeds(risk, *keeping, soon=soon)

    def update(self, t: float, prediction: Risk | None) -> int:
        """Return the level at message time ``t`` [s] for ``prediction`` (None: no risk).

        Raises ``ValueError`` for a non-finite ``t``. A step back in time beyond
        ``backward_jump`` resets first; a smaller one is treated as no time elapsed.
        """
        if not math.isfinite(t):
            raise ValueError(f"warning update needs a finite message time, got t={t}")
        if math.isfinite(self._last_t) and t < self._last_t - self.backward_jump:
            self.reset()
        now = t if not math.isfinite(self._last_t) else max(t, self._last_t)
        self._last_t = now
        if prediction is not None:
            for level, raising, keeping, soon in self._levels:
                held = level <= self.level and exceeds(prediction, *keeping, soon=soon)
                if held or exceeds(prediction, *raising, soon=soon):
                    self._last_kept[level] = now
        if self._last_kept:
            hold = self.config.hold_time
            self.level = max((level for level, since in self._last_kept.items()
                              if now - since < hold or since == now), default=NONE)
        else:
            self.level = NONE
        return self.level


def warnings_only(levels: np.ndarray) -> np.ndarray:
    """Return published ``levels`` with :data:`UNAVAILABLE` as :data:`NONE` (to count warnings).

    Warning episodes, lead times and false warnings are counted on the known levels; the time
    a recording spends unavailable is counted apart (``time_unavailable`` of the survey).
    """
    levels = np.asarray(levels).astype(int)
    return np.where(levels == UNAVAILABLE, NONE, levels)


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Index ranges ``[start, end]`` (both included) of the maximal runs where ``mask`` holds.

    With ``mask = level >= CAUTION`` these are the warning episodes of a recorded run.
    """
    on = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]]).astype(int)
    edges = np.diff(on)
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1))
