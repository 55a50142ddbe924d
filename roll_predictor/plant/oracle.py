"""Held-steer oracle: fork the truth plant, hold the steering, see when the wheels lift.

The question a time to rollover answers is "if the driver keeps this steering, when does the
load transfer reach the limit?". The plant answers it exactly: at a fork instant ``t0`` of a
simulated run its state (lateral velocity, yaw rate, roll and tip angles and rates, pose) is
copied from the recorded truth, the road-wheel angle is held at its true value at ``t0``, the
speed and road-bank profiles of the manoeuvre continue unchanged, and the plant is integrated
over the horizon. The oracle's time to rollover is the first time its ``|LTR| >= limit``
(linear interpolation between the plant's steps; 0 if it is already there; ``None`` if it does
not come within the horizon). Units SI; LTR as in :mod:`.simulate` (> 0 in a left turn).

Reference for :mod:`roll_predictor.prediction` (benchmarks/bench_prediction.py --oracle, and
the prediction tests); never used by the shipped core.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from ..model.vehicle import VehicleParams
from .dynamics import AUX_INDEX, PlantConfig
from .kinds import PlantSettings, make_plant
from .scenarios import Manoeuvre, Scenario, get_scenario
from .simulate import SimulationResult

#: Truth columns that make up the plant state tuple, in :meth:`Plant.run`'s order.
STATE_COLUMNS: tuple[str, ...] = ("vy", "yaw_rate", "roll_rate", "roll", "tip_rate",
                                  "tip_angle", "x", "y", "heading", "distance")
_LEFT, _RIGHT = AUX_INDEX["n_left"], AUX_INDEX["n_right"]


@dataclass(frozen=True)
class ForkResult:
    """One held-steer fork.

    Attributes:
        t: fork instant [s] (run time).
        steer: held road-wheel angle [rad].
        time_to_rollover: first time [s] after ``t`` that the fork's ``|LTR|`` reaches the
            limit, ``None`` if not within the horizon.
        peak_ltr: largest ``|LTR|`` of the fork up to its crossing or the horizon.
    """

    t: float
    steer: float
    time_to_rollover: Optional[float]
    peak_ltr: float


class _Crossed(Exception):
    def __init__(self, t: float) -> None:
        super().__init__(t)
        self.t = t


class HeldSteerOracle:
    """Forks of one simulated run of ``scenario`` on ``vehicle`` with plant ``config``.

    Args:
        scenario: the scenario of the run (rebuilt with ``seed`` for its speed and bank
            profiles, which the forks continue).
        vehicle: the plant's vehicle (the run's, not necessarily the configured one).
        config: the plant configuration of the run.
        seed: the run's seed.
        horizon: fork length [s].
        limit: LTR limit.
    """

    def __init__(self, scenario: Scenario | str, vehicle: VehicleParams,
                 config: PlantSettings = PlantConfig(), seed: int = 0, horizon: float = 3.0,
                 limit: float = 0.9) -> None:
        self.manoeuvre = get_scenario(scenario).build(vehicle, seed, config)
        self.plant = make_plant(vehicle, config)
        self.horizon = float(horizon)
        self.limit = float(limit)

    def fork(self, truth: dict[str, np.ndarray], index: int,
             state: Optional[np.ndarray] = None) -> ForkResult:
        """Fork at truth sample ``index`` (see the module docstring).

        ``state``: the plant's full state at that sample where the truth columns do not make
        it up (:attr:`SimulationResult.plant_state` of the CommonRoad truck).
        """
        t0 = float(truth["t"][index])
        start = (tuple(float(truth[name][index]) for name in STATE_COLUMNS) if state is None
                 else tuple(float(v) for v in state))
        steer = float(truth["steer"][index])
        ltr0 = float(truth["ltr"][index])
        if abs(ltr0) >= self.limit:
            return ForkResult(t0, steer, 0.0, abs(ltr0))
        base = self.manoeuvre
        state = {"prev": (0.0, abs(ltr0)), "peak": abs(ltr0)}
        limit = self.limit

        def watch(t: float, aux: tuple) -> None:
            n_l, n_r = aux[_LEFT], aux[_RIGHT]
            ltr = abs((n_r - n_l) / (n_r + n_l)) if n_r + n_l > 0.0 else 1.0
            t_prev, ltr_prev = state["prev"]
            if ltr >= limit:
                frac = (limit - ltr_prev) / (ltr - ltr_prev) if ltr > ltr_prev else 1.0
                raise _Crossed(t_prev + frac * (t - t_prev))
            state["prev"] = (t, ltr)
            state["peak"] = max(state["peak"], ltr)

        held = Manoeuvre(
            f"{base.name}_fork", self.horizon, lambda t: base.speed(t0 + t),
            lambda t, st, v: steer, lambda t: base.bank(t0 + t), on_step=watch)
        try:
            self.plant.run(held, {}, start=start)
        except _Crossed as crossed:
            return ForkResult(t0, steer, max(crossed.t, 0.0), limit)
        return ForkResult(t0, steer, None, state["peak"])

    def forks(self, result: SimulationResult, times: np.ndarray) -> list[ForkResult]:
        """Forks at the truth samples nearest ``times`` [s] (within the run)."""
        truth = result.truth
        idx = np.clip(np.searchsorted(truth["t"], times), 0, len(truth["t"]) - 1)
        states = result.plant_state
        return [self.fork(truth, int(i), None if states is None else states[int(i)])
                for i in idx]


def fork_window(result: SimulationResult, period: float, steer_threshold: float = 0.002,
                before: float = 0.5, after: float = 2.0, start: float = 0.0) -> np.ndarray:
    """Fork instants [s] every ``period`` over the part of a run that steers.

    From ``before`` seconds ahead of the first true road-wheel angle above
    ``steer_threshold`` [rad] to ``after`` seconds past the last one (or the end of the run,
    less one second so the estimate has settled over the whole window). ``start`` [s]: where
    the manoeuvre begins (after a warm-up, :mod:`roll_predictor.plant.warm_up`): only the
    steering from there counts, and the window opens one second after it at the earliest, so
    the instants are those of the manoeuvre run on its own, shifted by ``start``.
    """
    t, steer = result.truth["t"], np.abs(result.truth["steer"])
    on = np.flatnonzero((steer > steer_threshold) & (t >= start))
    if on.size == 0:
        return np.array([])
    lo = max(t[on[0]] - before, start + 1.0)
    hi = min(t[on[-1]] + after, t[-1])
    return start + np.arange(lo - start, hi - start + 1e-9, period)


def first_within(forks: list[ForkResult], threshold: float) -> float:
    """First fork instant [s] whose oracle crosses within ``threshold`` [s] (nan if none).

    Where a prediction that agrees with the oracle would first raise a warning level whose
    time threshold is ``threshold`` (``warning.critical_time`` or ``caution_time``).
    """
    for fork in forks:
        if fork.time_to_rollover is not None and fork.time_to_rollover <= threshold:
            return fork.t
    return math.nan


def ttr_or_nan(value: Optional[float]) -> float:
    """Return a time to rollover as a float (nan for none)."""
    return math.nan if value is None else float(value)


def compare(forks: list[ForkResult], run: dict[str, Any], critical_time: float,
            caution_time: float) -> dict[str, np.ndarray]:
    """Per fork: oracle and predicted times to rollover, and the shipped level, at the fork.

    ``run`` is :func:`roll_predictor.offline.run_core`'s output; the prediction is the last
    filter step at or before the fork instant. Returns arrays ``t``, ``oracle``, ``predicted``
    (nan: no crossing within the horizon), ``level``, and the booleans ``oracle_critical``,
    ``predicted_critical``, ``oracle_caution``, ``predicted_caution`` (a crossing within
    ``critical_time`` / ``caution_time``).
    """
    t = np.array([f.t for f in forks])
    oracle = np.array([ttr_or_nan(f.time_to_rollover) for f in forks])
    idx = np.clip(np.searchsorted(run["t"], t, side="right") - 1, 0, len(run["t"]) - 1)
    predicted = run["time_to_rollover"][idx]
    out = {"t": t, "oracle": oracle, "predicted": predicted, "level": run["level"][idx]}
    for name, limit in (("critical", critical_time), ("caution", caution_time)):
        out[f"oracle_{name}"] = np.nan_to_num(oracle, nan=np.inf) <= limit
        out[f"predicted_{name}"] = np.nan_to_num(predicted, nan=np.inf) <= limit
    return out


def summary(rows: list[dict[str, np.ndarray]]) -> dict[str, float]:
    """Oracle figures over the forks of ``rows`` (outputs of :func:`compare`).

    ``forks``; ``both`` (forks where both cross within the horizon); ``error_median`` and
    ``error_p90`` (of predicted - oracle [s], and of its magnitude, over ``both``);
    ``false_critical``, ``missed_critical``, ``false_caution``, ``missed_caution`` (fractions
    of all forks where only the prediction / only the oracle crosses within the level's time);
    ``level_false_critical`` and ``level_missed_critical``: the same for the shipped warning
    level 2 against the oracle's crossing within the critical time.
    """
    cat = {k: np.concatenate([r[k] for r in rows]) for k in rows[0]} if rows else {}
    n = len(cat.get("t", []))
    if n == 0:
        return {"forks": 0}
    both = np.isfinite(cat["oracle"]) & np.isfinite(cat["predicted"])
    err = cat["predicted"][both] - cat["oracle"][both]
    out = {"forks": n, "both": int(both.sum()),
           "error_median": float(np.median(err)) if err.size else math.nan,
           "error_p90": float(np.percentile(np.abs(err), 90)) if err.size else math.nan}
    for name in ("critical", "caution"):
        o, p = cat[f"oracle_{name}"], cat[f"predicted_{name}"]
        out[f"false_{name}"] = float(np.mean(p & ~o))
        out[f"missed_{name}"] = float(np.mean(o & ~p))
    level = cat["level"] >= 2
    out["level_false_critical"] = float(np.mean(level & ~cat["oracle_critical"]))
    out["level_missed_critical"] = float(np.mean(cat["oracle_critical"] & ~level))
    return out


#: Lead rule: a level is due at the first instant the held plant crosses within its time less
#: this margin [s] (so that a borderline instant does not count) ...
LEAD_MARGIN = 0.1
#: ... and must come no later than this [s] after that instant.
LEAD_LAG = 0.15


@dataclass(frozen=True)
class LeadCheck:
    """The lead rule for one warning level on one run.

    Attributes:
        level: ``"caution"`` or ``"critical"``.
        first: the prediction's first instant [s] at (or above) the level (nan: never).
        earliest: first fork instant [s] whose held plant crosses within the level's time
            (nan: none); a warning before it is false.
        due: first fork instant [s] whose held plant crosses within the level's time less
            :data:`LEAD_MARGIN` (nan: none); on a run that reaches the limit the warning is late
            after ``due + LEAD_LAG``.
        reaches: whether the run's |LTR| reaches the limit.
        ok: the rule holds.
        reason: ``""`` if it holds, else ``"early by ..."`` (``"early (not due by then)"``: no
            fork up to the warning crosses within the time), ``"late by ..."`` or
            ``"missing"``.
    """

    level: str
    first: float
    earliest: float
    due: float
    reaches: bool
    ok: bool
    reason: str


def lead_check(level: str, first: float, earliest: float, due: float, reaches: bool,
               resolution: float = 0.0, lag: float = LEAD_LAG) -> LeadCheck:
    """Apply the lead rule (see :class:`LeadCheck`).

    ``resolution`` [s]: the fork period; a warning up to that much before ``earliest`` is not
    early (the held plant may have crossed within the time between two forks).
    """
    reason = ""
    if math.isfinite(first) and not (math.isfinite(earliest) and first >= earliest - resolution):
        ahead = earliest - first if math.isfinite(earliest) else math.inf
        reason = (f"early by {ahead:.2f} s" if math.isfinite(ahead)
                  else "early (not due by then)")
    elif reaches and math.isfinite(due):
        if not math.isfinite(first):
            reason = "missing"
        elif first > due + lag:
            reason = f"late by {first - due - lag:.2f} s"
    return LeadCheck(level, first, earliest, due, reaches, not reason, reason)


def monotonicity_violations(firsts: list[float], tolerance: float) -> list[tuple[int, int]]:
    """Pairs ``(i, j)``, ``i < j``, where run ``j`` (more severe) warns later than run ``i``.

    ``firsts``: first instants [s] of one warning level over a sweep, least severe first, on a
    common clock (nan: never, i.e. later than any instant). A pair violates if run ``j``'s
    first instant is more than ``tolerance`` [s] (one prediction period) after run ``i``'s.
    """
    late = [math.inf if not math.isfinite(f) else f for f in firsts]
    return [(i, j) for i in range(len(late)) for j in range(i + 1, len(late))
            if math.isfinite(late[i]) and late[j] > late[i] + tolerance]


def first_crossings(oracle: HeldSteerOracle, result: SimulationResult, times: np.ndarray,
                    thresholds: dict[str, float], until: dict[str, float]
                    ) -> dict[str, float]:
    """First fork instant [s] whose held plant crosses within each threshold [s] (nan: none).

    Forks in time order at ``times`` and stops for a threshold once found or past its
    ``until`` [s] (beyond which its first instant does not change a verdict); every threshold
    must be within the oracle's horizon.
    """
    found = {name: math.nan for name in thresholds}
    open_ = set(thresholds)
    truth, states = result.truth, result.plant_state
    idx = np.clip(np.searchsorted(truth["t"], times), 0, len(truth["t"]) - 1)
    for t, i in zip(times, idx):
        open_ = {n for n in open_ if t <= until[n]}
        if not open_:
            break
        fork = oracle.fork(truth, int(i), None if states is None else states[int(i)])
        ttr = math.inf if fork.time_to_rollover is None else fork.time_to_rollover
        for name in [n for n in open_ if ttr <= thresholds[n]]:
            found[name] = float(t)
            open_.discard(name)
    return found
