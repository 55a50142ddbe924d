"""What identification found: parameter estimates, the fit trace and the printed report."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..model.vehicle import GRAVITY, VehicleParams
from .config import Z95
from .recording import Segment, StandstillEstimate


@dataclass(frozen=True)
class ParameterEstimate:
    """One fitted vehicle parameter.

    Attributes:
        name: vehicle field name; ``unit`` its unit.
        value: fitted value (nan when not identifiable).
        lower, upper: 95 % interval (nan when not computed).
        base: the value it starts from and keeps when not identifiable.
        identifiable: whether the data determine it.
        reason: why not (empty when identifiable).
        correlated_with, correlation: the most correlated other fitted parameter.
    """

    name: str
    unit: str
    value: float
    lower: float
    upper: float
    base: float
    identifiable: bool
    reason: str = ""
    correlated_with: str = ""
    correlation: float = math.nan

    @property
    def relative_half_width(self) -> float:
        """Half the interval width relative to the value [-]."""
        return 0.5 * (self.upper - self.lower) / abs(self.value)


@dataclass
class FitTrace:
    """Measured and fitted channels on the fit grid, segments joined by nan rows (for plots).

    ``channels`` names the columns of ``measured`` and ``fitted`` (yaw rate [rad/s], lateral
    specific force [m/s²], roll rate [rad/s]); ``t`` [s] is time within each recording.
    """

    channels: tuple[str, ...]
    t: np.ndarray
    measured: np.ndarray
    fitted: np.ndarray


@dataclass(frozen=True)
class RollGradientFit:
    """Steady-state roll gradient ``k = phi / a_y`` [rad/(m/s²)] from quasi-steady turns.

    No tyre model and no speed limit: in a quasi-steady turn ``a_y = V r`` (constant side
    slip) and an IMU on the sprung mass measures ``acc_y = a_y + g phi + offset``, so
    ``acc_y - V gyro_z = g k V gyro_z + offset`` is a straight line through the turns and the
    straights between them (one offset per recording: accelerometer offset and mean road bank).
    The roll-rate gyro, integrated over each moving run, gives an independent value
    (``phi = k V gyro_z + phi_0 + drift t`` per run). A cab-mounted IMU sees cab and frame
    roll together, and so does this gradient (what the filter needs for such an IMU).

    Attributes:
        value, std: the accelerometer estimate and its standard deviation [rad/(m/s²)] (residual
            variance and autocorrelation included, and, with three turns or more, the spread
            of the estimate between turns: the ground's bank, which one offset per recording
            cannot follow); nan when not fitted.
        gyro_value, gyro_std: the roll-rate-gyro estimate (nan without a roll-rate channel).
        duration: quasi-steady samples used [s]; ``excitation``: their std(V gyro_z) [m/s²];
            ``max_ay``: their largest |V gyro_z| [m/s²]; ``speeds``: their speed range [m/s].
        reason: why it is not identifiable (empty when it is).
        applied_to: the vehicle field it set (empty if none).
        turns: the turns among the samples (stretches of ``|V gyro_z|`` >= the excitation
            threshold).
    """

    value: float
    std: float
    gyro_value: float
    gyro_std: float
    duration: float
    excitation: float
    max_ay: float
    speeds: tuple[float, float]
    reason: str
    applied_to: str = ""
    turns: int = 0

    @property
    def identifiable(self) -> bool:
        """Whether the data determine the roll gradient."""
        return not self.reason

    def lines(self, model_gradient: float) -> list[str]:
        """Report lines; ``model_gradient`` is the identified vehicle's gradient [rad/(m/s²)]."""
        deg = math.degrees
        head = (f"roll gradient from quasi-steady turns ({self.turns} turns, "
                f"{self.duration:.1f} s, {self.speeds[0]:.1f}-{self.speeds[1]:.1f} m/s, "
                f"|a_y| <= {self.max_ay:.2f}, std {self.excitation:.2f} m/s^2):")
        if not self.identifiable:
            return [head, f"  not fitted: {self.reason}"]
        out = [head, f"  accelerometer {deg(self.value):.3f} +- {deg(Z95 * self.std):.3f} "
                     f"deg/(m/s^2) (95 %)"]
        if math.isfinite(self.gyro_value):
            out.append(f"  roll-rate gyro {deg(self.gyro_value):.3f} +- "
                       f"{deg(Z95 * self.gyro_std):.3f} deg/(m/s^2) (check)")
        where = (f"set {self.applied_to}" if self.applied_to
                 else "not applied (fit neither roll_stiffness nor roll_moment_arm, or the "
                      "3-DOF fit identified them)")
        out.append(f"  {where}; the vehicle's gradient m_s h_s/(K_phi - m_s g h_s) is "
                   f"{deg(model_gradient):.3f} deg/(m/s^2)")
        return out


@dataclass
class IdentificationResult:
    """What :func:`identify` found; :meth:`format_table` prints it."""

    vehicle: VehicleParams
    base: VehicleParams
    parameters: list[ParameterEstimate]
    fixed: dict[str, float]
    segments: list[Segment]
    standstill: list[StandstillEstimate]
    nuisance: dict[str, tuple[float, float]] = field(default_factory=dict)
    channel_rms: dict[str, float] = field(default_factory=dict)
    singular_values: np.ndarray = field(default_factory=lambda: np.zeros(0))
    autocorrelation_time: float = math.nan
    trace: FitTrace | None = None
    recordings: list[str] = field(default_factory=list)
    roll_gradient: RollGradientFit | None = None

    def estimate(self, name: str) -> ParameterEstimate:
        """Return the estimate of the fitted parameter ``name`` (``KeyError`` if not fitted)."""
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(name)

    @property
    def unidentifiable(self) -> list[str]:
        """Names of the fitted parameters the data cannot determine."""
        return [p.name for p in self.parameters if not p.identifiable]

    def format_table(self) -> str:
        """Human-readable report: parameter table, reasons, nuisance values, segments."""
        lines = [f"{'parameter':<27} {'value':>12} {'95 % interval':>27} {'base':>11}  "
                 "identifiable"]
        for p in self.parameters:
            if p.identifiable:
                interval = f"[{p.lower:.5g}, {p.upper:.5g}] +-{100 * p.relative_half_width:.1f}%"
                lines.append(f"{p.name:<27} {p.value:>12.5g} {interval:>27} {p.base:>11.5g}  "
                             f"yes")
            else:
                lines.append(f"{p.name:<27} {'-':>12} {'-':>27} {p.base:>11.5g}  no (kept base)")
        lines.append("units: " + ", ".join(f"{p.name} {p.unit}" for p in self.parameters))
        why = [f"  {p.name}: {p.reason}" for p in self.parameters if not p.identifiable]
        if why:
            lines += ["not identifiable from these data:"] + why
        strong = [f"  {p.name} ~ {p.correlated_with}: {p.correlation:+.3f}"
                  for p in self.parameters if abs(p.correlation) > 0.9]
        if strong:
            lines += ["strong parameter correlations:"] + strong
        if self.fixed:
            given = ", ".join(f"{k}={v:g}" for k, v in self.fixed.items())
            lines.append(f"given (--fix): {given}")
        lines += self._segment_lines() + self._nuisance_lines() + self._standstill_lines()
        if self.roll_gradient is not None:
            v = self.vehicle
            moment = v.sprung_mass * v.roll_moment_arm
            lines += self.roll_gradient.lines(moment / (v.roll_stiffness - moment * GRAVITY))
        return "\n".join(lines)

    def _segment_lines(self) -> list[str]:
        used = [s for s in self.segments if s.used]
        lines = [f"segments: {len(used)} of {len(self.segments)} used, "
                 f"{sum(s.duration for s in used):.1f} s"]
        for s in self.segments:
            lines.append(f"  [{s.recording}] {s.start:8.2f}-{s.stop:8.2f} s  excitation "
                         f"{s.excitation:.3f} m/s^2  {'used' if s.used else 'too little'}")
        if self.channel_rms:
            lines.append("residual RMS: " + ", ".join(f"{k} {v:.4g}"
                                                      for k, v in self.channel_rms.items())
                         + f"; autocorrelation time {self.autocorrelation_time:.1f} samples")
        if self.singular_values.size:
            lines.append("Jacobian singular values (fitted, log scale): " + ", ".join(
                f"{v:.3g}" for v in self.singular_values))
        return lines

    def _nuisance_lines(self) -> list[str]:
        if not self.nuisance:
            return []
        return ["nuisance (sensor offsets; +- 95 %):"] + [
            f"  {k:<22} {v:+.5g} +- {Z95 * s:.2g}" for k, v, s in
            ((k, *vs) for k, vs in self.nuisance.items() if not k.split("[")[0].endswith("_0"))]

    def _standstill_lines(self) -> list[str]:
        if not self.standstill:
            return ["standstill: no segment at rest for the IMU offsets"]
        lines = ["standstill (IMU offsets; offset and mount roll are one measurement, "
                 "road bank included):"]
        for s in self.standstill:
            lines.append(f"  [{s.recording}] {s.start:.2f}-{s.stop:.2f} s: acc_y offset "
                         f"{s.acc_y_offset:+.4f} m/s^2 or mount roll "
                         f"{math.degrees(s.mount_roll):+.3f} deg; gyro_x "
                         f"{s.gyro_x_offset:+.5f}, gyro_z {s.gyro_z_offset:+.5f} rad/s")
        return lines
