"""``/diagnostics`` from the pipeline's health counters (a small diagnostic_updater stand-in).

One :class:`DiagnosticsReporter` keeps the counts of the previous report so that each report
gives per-period figures: per input (``imu``, ``steering``, ``speed``) the rate, the age of the
newest sample, the received and dropped counts with reasons; for the filter the active flag and
why it is inactive, the mean NIS per degree of freedom, innovation-gate rejections, resets and
callback errors. All times are ROS time (the node clock, simulated under replay) and message
stamps, never wall time. Levels:

========  ==================================================================================
OK        input: arriving and fresh; filter: active and consistent, or inactive only because
          the vehicle is slow
WARN      input: samples dropped in the period (the latest reason named, e.g. the implausible
          value), IMU samples missing from the stamps (> ``MISSING_WARN`` of the period's),
          stamps ahead of or (IMU) behind the node clock by more than ``input_timeout`` (the
          IMU's freshness is then judged by its arrival); filter: inactive for a missing,
          stale or rejected input, active on IMU stamps that far behind the node clock,
          resets (the latest named, e.g. a divergence), gate rejections (> 10 % of steps) or
          NIS per dof > ``NIS_WARN``
ERROR     callback errors (exceptions caught) in the period
STALE     input: never received or older than ``input_timeout``; filter: no IMU step in the
          period
========  ==================================================================================

A ``load estimation`` status reports ``load_estimation.*`` (always present; OK): enabled,
whether the latest step was excited (learning), the number of learning updates, the learned
roll gradient [deg/(m/s²)], roll stiffness and damping and the current h_s ± std [m]; while
holding, why (speed, |LTR| or too little excitation, naming the setting) and what driving would
teach it ("holding because"). When nothing is learned, the
message says why (switched off, or no roll-rate gyro on the sprung mass) and the values hold
the configured vehicle's h_s.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, Mapping

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from ..inputs import INPUTS
from ..learning.roll_adaptation import roll_gradient
from ..pipeline import StepResult
from ..prediction.warning import LEVEL_NAMES, UNAVAILABLE

OK, WARN, ERROR, STALE = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR,
                          DiagnosticStatus.STALE)

#: Mean NIS per degree of freedom above which the filter is reported inconsistent (WARN).
NIS_WARN = 5.0

#: Share of active steps with a gate rejection above which the filter status is WARN.
REJECTION_WARN = 0.1

#: Share of IMU samples missing from the stamps in a period above which the input is WARN.
MISSING_WARN = 0.01

#: Inactive reasons that are a normal driving condition, not a fault.
NORMAL_INACTIVE = ("speed below minimum",)


@dataclass
class FilterStats:
    """Per-step figures accumulated by the node between two reports."""

    steps: int = 0
    active_steps: int = 0
    nis_sum: float = 0.0
    dof_sum: int = 0
    rejected: int = 0
    last_active: bool = False
    unavailable_steps: int = 0
    last_level: int = 0

    def add(self, result: StepResult) -> None:
        """Account for one filter step."""
        self.steps += 1
        self.last_active = bool(result.active)
        self.last_level = result.published_level
        self.unavailable_steps += self.last_level == UNAVAILABLE
        if result.active:
            self.active_steps += 1
            self.rejected += len(result.rejected)
            if math.isfinite(result.nis) and result.accepted:
                self.nis_sum += float(result.nis)
                self.dof_sum += len(result.accepted)

    @property
    def nis_per_dof(self) -> float:
        """Mean NIS per accepted channel (≈ 1 for a consistent filter), NaN if none."""
        return self.nis_sum / self.dof_sum if self.dof_sum else math.nan


@dataclass
class _Previous:
    now: float = math.nan
    received: dict[str, int] = field(default_factory=dict)
    dropped: dict[str, int] = field(default_factory=dict)
    resets: int = 0
    errors: int = 0
    missing: dict[str, int] = field(default_factory=dict)


def _kv(values: Mapping[str, Any]) -> list[KeyValue]:
    return [KeyValue(key=k, value=_fmt(v)) for k, v in values.items()]


def _fmt(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def status(name: str, level: bytes, message: str, values: Mapping[str, Any],
           hardware_id: str = "") -> DiagnosticStatus:
    """One ``DiagnosticStatus``."""
    return DiagnosticStatus(level=level, name=name, message=message, hardware_id=hardware_id,
                            values=_kv(values))


class DiagnosticsReporter:
    """Builds ``DiagnosticArray`` messages from the pipeline and the node's counters.

    Args:
        node_name: prefix of the status names; the node passes its fully qualified name
            (``/truck1/roll_predictor: imu input`` ...), so that several nodes on the global
            ``/diagnostics`` stay apart.
        hardware_id: ``hardware_id`` of every status (the node: its fully qualified name).
    """

    def __init__(self, node_name: str, hardware_id: str = "") -> None:
        self.node_name = node_name
        self.hardware_id = hardware_id
        self._prev = _Previous()

    def statuses(self, now: float, pipeline: Any, node_drops: Mapping[str, Counter],
                 errors: Mapping[str, int], stats: FilterStats) -> list[DiagnosticStatus]:
        """Statuses at ROS time ``now`` [s]; remembers the counts for the next period."""
        period = now - self._prev.now if math.isfinite(self._prev.now) else math.nan
        timeout = pipeline.inputs.config.input_timeout
        out = [self._input_status(name, now, period, pipeline.inputs.health[name],
                                  node_drops.get(name, Counter()), timeout)
               for name in INPUTS]
        out.append(self._filter_status(pipeline, errors, stats))
        out.append(self._load_status(pipeline))
        self._prev.now = now
        return out

    def array(self, stamp: Any, statuses: list[DiagnosticStatus]) -> DiagnosticArray:
        """``DiagnosticArray`` with ``header.stamp = stamp``."""
        msg = DiagnosticArray(status=statuses)
        msg.header.stamp = stamp
        return msg

    # ------------------------------------------------------------------ inputs
    def _input_status(self, name: str, now: float, period: float, health: Any,
                      node_drops: Counter, timeout: float) -> DiagnosticStatus:
        dropped = Counter(health.dropped) + Counter(node_drops)
        received = int(health.received) + sum(node_drops.values())
        total_dropped = sum(dropped.values())
        new_received = received - self._prev.received.get(name, 0)
        new_dropped = total_dropped - self._prev.dropped.get(name, 0)
        self._prev.received[name], self._prev.dropped[name] = received, total_dropped
        new_missing = health.missing - self._prev.missing.get(name, 0)
        self._prev.missing[name] = health.missing
        rate = new_received / period if period > 0 else math.nan
        age = now - health.last_stamp if math.isfinite(health.last_stamp) else math.inf
        behind = -health.ahead if math.isfinite(health.ahead) else 0.0
        if behind > timeout:  # stamps on another clock, or late: freshness by arrival
            age = now - health.arrival
        values = {"rate [Hz]": rate, "age [s]": age, "received": received,
                  "dropped": total_dropped, "dropped in period": new_dropped}
        if math.isfinite(health.ahead):
            values["stamp behind node clock [s]"] = behind
        values.update({f"dropped: {reason}": n for reason, n in sorted(dropped.items())})
        if health.last_drop:
            values["last dropped"] = health.last_drop
        if math.isfinite(health.period):
            values.update({"observed rate [Hz]": 1.0 / health.period,
                           "missing (stamp gaps)": health.missing,
                           "missing in period": new_missing})
        drops = (f"{new_dropped} dropped in the last period ({', '.join(sorted(dropped))}; "
                 f"latest: {health.last_drop})")
        if received == 0:
            level, message = STALE, "no message received"
        elif not math.isfinite(health.last_stamp):
            level, message = STALE, ("no valid message received" if new_dropped == 0
                                     else f"no valid message received; {drops}")
        elif age > timeout:
            level, message = STALE, f"stale: newest sample {age:.3g} s old (limit {timeout:g} s)"
            if new_dropped > 0:
                message += f"; {drops}"
        elif age < -timeout:
            level, message = WARN, (f"stamps {-age:.3g} s ahead of the node clock (clocks not "
                                    f"synchronised?)")
        elif behind > timeout:
            level, message = WARN, (f"stamps {behind:.3g} s behind the node clock (clocks not "
                                    f"synchronised, or the samples arrive that late)")
        elif new_dropped > 0:
            level, message = WARN, drops
        elif new_missing > MISSING_WARN * (new_received + new_missing):
            level, message = WARN, (f"{new_missing} sample(s) missing in the last period (gaps "
                                    f"in the stamps at {1.0 / health.period:.4g} Hz)")
        else:
            level, message = OK, "ok" if math.isnan(rate) else f"ok, {rate:.4g} Hz"
        return status(f"{self.node_name}: {name} input", level, message, values,
                      self.hardware_id)

    # ------------------------------------------------------------------ filter
    def _filter_status(self, pipeline: Any, errors: Mapping[str, int], stats: FilterStats
                       ) -> DiagnosticStatus:
        resets = sum(pipeline.resets.values())
        total_errors = sum(errors.values())
        new_resets = resets - self._prev.resets
        new_errors = total_errors - self._prev.errors
        self._prev.resets, self._prev.errors = resets, total_errors
        nis = stats.nis_per_dof
        reason = pipeline.inactive_reason
        mode, blend = pipeline.model_mode, pipeline.model_blend
        values = {"active": stats.last_active, "inactive reason": reason or "-",
                  "model": mode, "dynamic model share": blend,
                  "steps in period": stats.steps, "active steps in period": stats.active_steps,
                  "NIS per dof": nis, "gate rejections in period": stats.rejected,
                  "resets": resets, "callback errors": total_errors,
                  "warning level": LEVEL_NAMES[stats.last_level] if stats.steps else "-",
                  "warning unavailable steps in period": stats.unavailable_steps}
        values.update({f"resets: {r}": n for r, n in sorted(pipeline.resets.items())})
        values.update({f"errors: {k}": n for k, n in sorted(errors.items())})
        if pipeline.last_reset:
            values["last reset"] = pipeline.last_reset
        behind = -pipeline.inputs.health["imu"].ahead
        level, message = self._filter_level(stats, reason, nis, new_resets, new_errors,
                                            pipeline.last_reset)
        if level == OK and stats.last_active and behind > pipeline.inputs.config.input_timeout:
            level, message = WARN, (f"active on IMU stamps {behind:.3g} s behind the node "
                                    f"clock: the estimate is that late, or the clocks differ")
        rate = pipeline.inputs.step_rate
        values["filter rate [Hz]"] = rate if rate > 0.0 else "every IMU sample"
        if rate > 0.0 and pipeline.inputs.config.filter_rate == 0.0:
            period = pipeline.inputs.health["imu"].period
            message += (f"; decimating: the {1.0 / period:.4g} Hz IMU "
                        f"averaged to {rate:g} Hz filter steps (filter.rate 0: automatic)")
        if stats.steps and stats.last_level == UNAVAILABLE:
            message += f"; ~/warning_level {UNAVAILABLE} (unavailable)"
        if stats.last_active and mode in ("kinematic", "blended"):
            message += f"; {mode} low-speed model ({100.0 * blend:.0f} % 3-DOF)"
        return status(f"{self.node_name}: filter", level, message, values, self.hardware_id)

    # ------------------------------------------------------------------ load estimation
    def _load_status(self, pipeline: Any) -> DiagnosticStatus:
        load = getattr(pipeline, "load", None)
        name = f"{self.node_name}: load estimation"
        if load is None:
            values = {"enabled": False, "roll_moment_arm [m]": pipeline.vehicle.roll_moment_arm}
            return status(name, OK, pipeline.adaptation.reason, values, self.hardware_id)
        h, h_std = load.roll_moment_arm, load.roll_moment_arm_std
        learned = load.vehicle()
        gradient = math.degrees(roll_gradient(learned))
        values = {"enabled": True, "excited": load.excited, "updates": load.updates,
                  "roll gradient [deg/(m/s^2)]": gradient,
                  "roll_stiffness [N m/rad]": learned.roll_stiffness,
                  "roll_damping [N m s/rad]": learned.roll_damping,
                  "roll_moment_arm [m]": h,
                  "roll_moment_arm std [m]": h_std}
        holding = load.holding
        if holding:
            values["holding because"] = holding
        state = f"holding ({holding})" if holding else "learning"
        message = (f"{state}; roll gradient {gradient:.2f} deg/(m/s^2), h_s {h:.3f} ± "
                   f"{h_std:.3f} m, {load.updates} update(s)")
        return status(name, OK, message, values, self.hardware_id)

    @staticmethod
    def _filter_level(stats: FilterStats, reason: str, nis: float, new_resets: int,
                      new_errors: int, last_reset: str = "") -> tuple[bytes, str]:
        if new_errors > 0:
            return ERROR, f"{new_errors} callback error(s) in the last period (see the log)"
        if stats.steps == 0:
            return STALE, "no filter step in the last period (no IMU data)"
        if not stats.last_active:
            if any(reason.startswith(r) for r in NORMAL_INACTIVE):
                return OK, f"inactive: {reason}"
            return WARN, f"inactive: {reason or 'starting'}"
        if new_resets > 0:
            return WARN, f"active; {new_resets} reset(s) in the last period ({last_reset})"
        if math.isfinite(nis) and nis > NIS_WARN:
            return WARN, f"active; innovations too large (NIS per dof {nis:.3g} > {NIS_WARN:g})"
        if stats.rejected > REJECTION_WARN * stats.active_steps:
            return WARN, f"active; {stats.rejected} measurement(s) rejected by the gate"
        return OK, "active" if math.isnan(nis) else f"active, NIS per dof {nis:.3g}"
