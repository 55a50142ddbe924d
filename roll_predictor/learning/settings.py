"""Settings of the online learning of the truck (parameters ``load_estimation.*``).

The learner (:mod:`.roll_adaptation`), its signals (:mod:`.gated_signals`) and its feedback into
the filter (:mod:`.adaptation`) read them; each is validated at construction and a
``ValueError`` names the parameter and its range.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any

from ..ranges import check_settings, setting


@dataclass(frozen=True)
class LoadEstimationConfig:
    """Configuration of the online load estimation (parameters ``load_estimation.*``).

    Read-only settings are fixed at start-up: what the learner builds once (band-pass,
    excitation filter, bounds, priors, replay window); the others are read at every step, so
    the node applies them at run time.
    """

    PREFIX = "load_estimation"

    enabled: bool = setting(
        "learn the truck online (off: the configured vehicle is used as is); needs the "
        "roll-rate gyro on the sprung mass (imu.mounting body or gravity_compensated, "
        "imu.use_roll_rate true): without it nothing is learned and /diagnostics says why",
        read_only=True, default=True)
    forgetting_time: float = setting(
        "forgetting time constant of the regression while excited", "s", 1.0, 1.0e5, default=120.0)
    sample_period: float = setting(
        "sample period of the learner: its band-pass, excitation gate and regression step "
        "once per period, on the period's inputs (decorrelates the band-passed samples)", "s",
        0.001, 10.0, default=0.1)
    band_low: float = setting(
        "high-pass corner of the regression band-pass", "Hz", 0.001, 5.0, read_only=True,
        default=0.03)
    band_high: float = setting(
        "low-pass corner of the regression band-pass", "Hz", 0.05, 50.0, read_only=True,
        default=1.5)
    excitation_window: float = setting(
        "time constant of the excitation RMS", "s", 0.05, 600.0, read_only=True, default=2.0)
    min_lateral_excitation: float = setting(
        "minimum RMS of the band-passed kinematic lateral acceleration (speed x yaw rate)",
        "m/s^2", 0.0, 20.0, default=0.25)
    min_roll_rate_excitation: float = setting(
        "minimum RMS of the band-passed roll rate", "rad/s", 0.0, 1.0, default=0.0005)
    min_speed: float = setting("no learning below this speed", "m/s", 0.0, 100.0, default=1.0)
    max_ltr: float = setting(
        "no learning while the filter's |LTR| exceeds this", "", 0.05, 2.0, default=0.6)
    update_period: float = setting(
        "period (message time) of feeding the vehicle back to the filter", "s", 0.01, 3600.0,
        default=1.0)
    min_relative_change: float = setting(
        "feed back only when a vehicle field changed by more than this fraction", "", 0.0, 1.0,
        default=0.01)
    rebuild_change: float = setting(
        "a feedback that changes the roll gradient m_s h_s / (K_phi - m_s g h_s) by more than "
        "this fraction rebuilds the filter from its "
        "checkpoint at a moment without lateral excitation (see checkpoint_std), replaying the "
        "samples since with the new vehicle (what the wrong vehicle taught the filter's "
        "accelerometer bias and side slip in the meantime is discarded)", "", 0.0, 10.0,
        default=0.0)
    max_rebuild_time: float = setting(
        "longest replay; older checkpoints are dropped (plain swap)", "s", 0.0, 600.0,
        read_only=True, default=30.0)
    rebuild_steps_per_update: int = setting(
        "recorded filter steps a rebuild replays per live filter step (a shadow filter catches up "
        "while the live one runs on with the new vehicle and takes over its state when it has; "
        "the backlog shrinks by this minus one per step, so a rebuild takes max_rebuild_time / "
        "(this - 1) at most, whatever the IMU rate)", "", 2, 100000, default=25)
    checkpoint_std: float = setting(
        "the rebuild checkpoint moves on only while the h_s standard deviation is at most this "
        "(the roll gradient's, relative, at most this / h_s): "
        "before, the filter's state (above all its accelerometer bias) is shaped by a vehicle "
        "that may be wrong, so a rebuild goes back to the start of the drive (or the oldest "
        "unexcited step within max_rebuild_time)", "m", 0.0, 5.0, default=0.05)
    min_roll_moment_arm: float = setting(
        "lower bound of the estimate (the configured h_s is always within the bounds)", "m",
        0.01, 5.0, read_only=True, default=0.3)
    max_roll_moment_arm: float = setting(
        "upper bound of the estimate (the configured h_s is always within the bounds)", "m",
        0.01, 5.0, read_only=True, default=2.0)
    arm_prior_std: float = setting(
        "relative prior standard deviation of h_s", "", 0.01, 2.0,
        read_only=True, default=0.3)
    stiffness_prior_std: float = setting(
        "relative prior standard deviation of the roll stiffness", "", 0.01,
        2.0, read_only=True, default=0.5)
    damping_prior_std: float = setting(
        "relative prior standard deviation of the roll damping", "", 0.01,
        2.0, read_only=True, default=0.7)
    significance: float = setting(
        "keep the configured vehicle until the learned roll gradient is more "
        "than this many of its standard deviations from the configured one, the learned one "
        "from then on (0: always the learned vehicle); see docs/load_estimation.md",
        "", 0.0, 10.0, default=2.0)
    hysteresis: float = setting(
        "once the configured gradient is rejected, the fed-back vehicle changes at the end of "
        "an excitation episode where the learned h_s, K_phi, C_phi have moved more than this "
        "many posterior standard deviations from it (Mahalanobis distance); at once, and "
        "again as learned at the end of the episode, at the rejection and where the roll "
        "gradient is known twice as well as when it was fed (0: at the end of every "
        "episode; see docs/load_estimation.md)", "", 0.0, 100.0, default=4.0)
    roll_noise_std: float = setting(
        "floor of the regression's band-passed roll error per sample (the RMS of its "
        "residuals is used above it)", "rad", 1.0e-6, 0.1, default=2.0e-4)

    def __post_init__(self) -> None:
        """Validate every field; ``ValueError`` names ``load_estimation.<field>`` and range."""
        check_settings(self)
        if self.min_roll_moment_arm >= self.max_roll_moment_arm:
            raise ValueError(f"load_estimation.min_roll_moment_arm = "
                             f"{self.min_roll_moment_arm} m must be below "
                             f"load_estimation.max_roll_moment_arm = "
                             f"{self.max_roll_moment_arm} m")
        if self.band_low >= self.band_high:
            raise ValueError(f"load_estimation.band_low = {self.band_low} Hz must be below "
                             f"load_estimation.band_high = {self.band_high} Hz")

    @classmethod
    def from_mapping(cls, values: dict[str, Any]) -> "LoadEstimationConfig":
        """Build from ``{field: value}`` (e.g. the node's ``load_estimation.*`` parameters)."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"unknown load_estimation parameter(s) {unknown}; known: "
                             f"{sorted(known)}")
        return replace(cls(), **values)
