"""Output-error fit of the vehicle parameters with the nuisance parameters projected out.

The 3-DOF model (:func:`roll_predictor.model.continuous_matrices`) is discretised exactly
(:func:`roll_predictor.discrete.zoh`, one batched exponential per speed-bin stack) and its IMU
channels come from the mounting model (:mod:`roll_predictor.measurement`) linearised at the
straight-ahead state; the first pass weights the channels by the filter's default measurement
noise (:class:`roll_predictor.estimator.FilterNoise`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Mapping, Sequence

import numpy as np
from scipy.optimize import least_squares

from ..estimation import measurement
from ..estimation.estimator import FilterNoise
from ..model.discrete import zoh
from ..model.vehicle import FIELD_NAMES, FIELD_SPECS, GRAVITY, VehicleParams
from ..model.yaw_roll import BETA, continuous_matrices, mass_matrix
from .config import IMU_FIELD, Z95, IdentifyConfig
from .recording import FitSegment, Segment
from .report import FitTrace, IdentificationResult, ParameterEstimate
from .statistics import autocorrelation_time

#: Columns of the simulated response: steering, steering offset, 4 initial-state components.
_N_COLUMNS = 6
_PENALTY = 1.0e3
#: The filter's noise defaults: one sample's standard deviation per channel (first-pass weights).
_NOISE = FilterNoise()


def _load_shifted(vehicle: VehicleParams) -> VehicleParams:
    """Vehicle with the axle stiffnesses at unit ``eta a_x`` (see :func:`continuous_batch`)."""
    return replace(
        vehicle,
        front_cornering_stiffness=vehicle.front_cornering_stiffness * (
            1.0 - 1.0 / (GRAVITY * vehicle.cg_to_rear_axle)),
        rear_cornering_stiffness=vehicle.rear_cornering_stiffness * (
            1.0 + 1.0 / (GRAVITY * vehicle.cg_to_front_axle)))


def continuous_batch(vehicle: VehicleParams, speeds: np.ndarray) -> tuple[np.ndarray, ...]:
    """Continuous model and its forward-acceleration terms at many speeds [m/s] at once.

    Returns ``(A, B, A_eta, B_eta, A_kin)`` stacked over ``speeds``: ``A`` and ``B`` of
    :func:`roll_predictor.model.continuous_matrices`, and the changes per m/s² of forward
    acceleration ``a_x``: the model while accelerating is ``A + a_x (eta A_eta + A_kin)``,
    ``B + a_x eta B_eta``. ``A_kin`` is the kinematic term ``m V' beta`` of the lateral equation
    (``v_y = V beta`` with a varying V), absent from the constant-speed 3-DOF model. ``A_eta``,
    ``B_eta``: braking moves load to the front axle and a tyre's cornering stiffness grows with
    its load; with ``eta`` [m] the CG height times the stiffness' load sensitivity
    ``dln K / dln F_z``, the axle stiffnesses become ``K_f (1 - eta a_x / (g l_r))`` and
    ``K_r (1 + eta a_x / (g l_f))``. ``A`` and ``B`` are linear in the stiffnesses, so the
    difference of the models at unit ``eta a_x`` is exact.
    """
    shifted = _load_shifted(vehicle)
    a, b = (np.array(m) for m in zip(*(continuous_matrices(vehicle, v) for v in speeds)))
    a1, b1 = (np.array(m) for m in zip(*(continuous_matrices(shifted, v) for v in speeds)))
    unit_beta = np.zeros(4)
    unit_beta[BETA] = -vehicle.mass
    a_kin = np.zeros((len(speeds), 4, 4))
    a_kin[:, :, BETA] = [np.linalg.solve(mass_matrix(vehicle, v), unit_beta) for v in speeds]
    return a, b, a1 - a, b1 - b, a_kin


def _output_matrices(a: np.ndarray, b: np.ndarray, speed: float, config: IdentifyConfig
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Channel rows ``(C, D)`` linearised at the straight-ahead state (x = 0)."""
    rows = measurement.OutputRows.from_model(a, b, speed)
    # At (x = 0, delta = 1) the channel values are D and their Jacobian is C.
    d, c = measurement.channels(config.channels, config.mounting, np.zeros(4), 1.0, rows)
    return c, d


def _bin_models(vehicle: VehicleParams, config: IdentifyConfig, speeds: np.ndarray, dt: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """Per-step model data from one model per speed bin.

    Returns ``(inverse, table)``: ``table[inverse[k]]`` holds, for step ``k``, the arrays
    ``F, G, C, D`` (ZOH and outputs at constant speed) and ``A_eta, B_eta, A_kin, C_eta, D_eta,
    C_kin`` (their changes per m/s² of forward acceleration, see
    :func:`continuous_batch`).
    """
    res = config.speed_resolution
    bins, inverse = np.unique((speeds / res).astype(int), return_inverse=True)
    centres = (bins + 0.5) * res  # bin centres, as DiscreteModelCache
    a, b, a_eta, b_eta, a_kin = continuous_batch(vehicle, centres)
    f, g = zoh(a, b, dt)
    rows = []
    ay = config.channels.index("lateral_accel")
    for i, v in enumerate(centres):
        c, d = _output_matrices(a[i], b[i], v, config)
        c_eta, d_eta = _output_matrices(a[i] + a_eta[i], b[i] + b_eta[i], v, config)
        c_kin, _ = _output_matrices(a[i] + a_kin[i], b[i], v, config)
        c_kin[ay, BETA] += 1.0  # a_y = V (beta' + r) + V' beta
        rows.append((c, d, c_eta - c, d_eta - d, c_kin - c))
    c, d, c_eta, d_eta, c_kin = (np.asarray(col) for col in zip(*rows))
    table = (f, g, c, d, a_eta, b_eta, a_kin, c_eta, d_eta, c_kin)
    return inverse, table


def simulate_responses(vehicle: VehicleParams, seg: FitSegment, config: IdentifyConfig,
                       eta: float = 0.0) -> np.ndarray:
    """Channel responses (N, n_ch, 6) of one segment, bias-free.

    Column 0 is the response to the measured steering from rest, column 1 to a unit constant
    steer, columns 2-5 the free responses to unit initial ``beta, r, phi_dot, phi``. ``eta``
    [m] scales the effect of forward acceleration on the axle stiffnesses
    (:func:`continuous_batch`); it enters to first order over each step.
    """
    inverse, table = _bin_models(vehicle, config, seg.speed_mid, seg.dt)
    f, g, c, d, a_eta, b_eta, a_kin, c_eta, d_eta, c_kin = (col[inverse] for col in table)
    ax = seg.accel_mid[:, None, None]
    f = f + seg.dt * ax * (eta * a_eta + a_kin)
    g = g + seg.dt * ax[:, :, 0] * eta * b_eta
    c = c + ax * (eta * c_eta + c_kin)
    d = d + ax[:, :, 0] * eta * d_eta
    n = len(seg.t)
    u = np.zeros((n, 4, _N_COLUMNS))
    u[:, :, 0] = g * seg.steer_mid[:, None]
    u[:, :, 1] = g
    states = np.empty((n, 4, _N_COLUMNS))
    x = np.zeros((4, _N_COLUMNS))
    x[:, 2:] = np.eye(4)
    for k in range(n):
        states[k] = x
        x = f[k] @ x + u[k]
    y = np.einsum("kci,kij->kcj", c, states)
    y[:, :, 0] += d * seg.steer[:, None]
    y[:, :, 1] += d
    return y


class _Problem:
    """Residuals of the fitted vehicle parameters with the nuisance parameters projected out."""

    def __init__(self, base: VehicleParams, names: Sequence[str], segments: list[FitSegment],
                 n_recordings: int, config: IdentifyConfig, std: np.ndarray) -> None:
        self.base, self.names, self.segments, self.config = base, list(names), segments, config
        self.n_ch = len(config.channels)
        self.n_rec = n_recordings
        self.weights = 1.0 / std
        self.n_linear = (1 + self.n_ch) * n_recordings + 4 * len(segments)

    def vehicle(self, theta: np.ndarray) -> VehicleParams:
        """Vehicle with the fitted parameters at ``base * exp(theta)`` (may raise ValueError).

        ``theta`` holds one log-multiplier per fitted parameter, then ``eta`` [m].
        """
        values = {n: getattr(self.base, n) * math.exp(v) for n, v in zip(self.names, theta)}
        return self.base.with_values(**values)

    def linear_parameter_names(self) -> list[str]:
        """Names of the nuisance parameters in solution order."""
        names = []
        for r in range(self.n_rec):
            names.append(f"steering_offset[{r}]")
            names += [f"{IMU_FIELD[c]}_bias[{r}]" for c in self.config.channels]
        for s in range(len(self.segments)):
            names += [f"{x}_0[{s}]" for x in ("beta", "r", "phi_dot", "phi")]
        return names

    def design(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Weighted target ``z - y_steer`` (stacked) and nuisance design matrix."""
        vehicle = self.vehicle(theta)
        targets, blocks = [], []
        n_ch = self.n_ch
        for s, seg in enumerate(self.segments):
            y = simulate_responses(vehicle, seg, self.config, float(theta[-1]))
            n = len(seg.t)
            block = np.zeros((n, n_ch, self.n_linear))
            r0 = seg.segment.recording * (1 + n_ch)
            block[:, :, r0] = -y[:, :, 1]
            block[:, np.arange(n_ch), r0 + 1 + np.arange(n_ch)] = 1.0
            s0 = (1 + n_ch) * self.n_rec + 4 * s
            block[:, :, s0:s0 + 4] = y[:, :, 2:]
            w = self.weights
            targets.append(((seg.z - y[:, :, 0]) * w).ravel())
            blocks.append((block * w[None, :, None]).reshape(n * n_ch, -1))
        return np.concatenate(targets), np.vstack(blocks)

    def solve(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Weighted residuals and nuisance solution at ``theta``."""
        target, phi = self.design(theta)
        # Normal equations on scaled columns (min-norm where the data cannot separate them).
        scale = np.sqrt(np.einsum("ij,ij->j", phi, phi))
        scale[scale == 0.0] = 1.0
        scaled = phi / scale
        p, *_ = np.linalg.lstsq(scaled.T @ scaled, scaled.T @ target, rcond=1e-10)
        p = p / scale
        return target - phi @ p, p

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        """Projected weighted residuals (a large constant for an invalid vehicle)."""
        try:
            return self.solve(theta)[0]
        except ValueError:
            return np.full(self.size, _PENALTY)

    @property
    def size(self) -> int:
        """Number of residuals."""
        return sum(len(s.t) for s in self.segments) * self.n_ch

    def full_jacobian(self, theta: np.ndarray, p: np.ndarray, step: float = 1e-5) -> np.ndarray:
        """Jacobian of the weighted residuals w.r.t. ``[theta, nuisance]`` (nuisance held)."""
        target, phi = self.design(theta)
        base = target - phi @ p
        cols = []
        for i in range(len(theta)):
            shifted = theta.copy()
            shifted[i] += step
            t2, phi2 = self.design(shifted)
            cols.append((t2 - phi2 @ p - base) / step)
        return np.column_stack(cols + [-phi])

    def channel_rms(self, residuals: np.ndarray) -> np.ndarray:
        """Unweighted residual RMS per channel."""
        return np.sqrt(np.mean(residuals.reshape(-1, self.n_ch) ** 2, axis=0)) / self.weights


@dataclass
class VehicleFit:
    names: list[str]
    theta: np.ndarray
    covariance: np.ndarray
    nuisance: np.ndarray
    residuals: np.ndarray
    problem: _Problem
    at_bound: np.ndarray
    tau: float
    singular_values: np.ndarray


def _initial_eta(base: VehicleParams, config: IdentifyConfig) -> float:
    """Start of ``eta``: CG height times a typical truck-tyre load sensitivity of 0.8."""
    h_cg = base.sprung_mass * (base.roll_center_height + base.roll_moment_arm) / base.mass
    low, high = config.load_transfer_height
    return float(np.clip(0.8 * h_cg, low + 1e-3, high - 1e-3))


def fit_vehicle(base: VehicleParams, names: list[str], segments: list[FitSegment],
                n_rec: int, config: IdentifyConfig, start: Mapping[str, float]) -> VehicleFit:
    """Two-pass weighted output-error fit of ``names`` and ``eta``, nuisance projected out.

    ``start`` maps names (and ``eta``) to starting log-multipliers (``eta`` in m).
    """
    low, high = math.log(config.bounds[0]), math.log(config.bounds[1])
    lower = np.r_[np.full(len(names), low), config.load_transfer_height[0]]
    upper = np.r_[np.full(len(names), high), config.load_transfer_height[1]]
    theta = np.array([start.get(n, 0.0) for n in names]
                     + [start.get("eta", _initial_eta(base, config))])
    std = np.array([_NOISE.measurement_std(c) for c in config.channels])
    for _ in range(2):
        problem = _Problem(base, names, segments, n_rec, config, std)
        sol = least_squares(problem.residuals, theta, bounds=(lower, upper), method="trf",
                            x_scale=1.0, diff_step=1e-4, ftol=1e-5, xtol=1e-4, max_nfev=40)
        theta = sol.x
        residuals, _ = problem.solve(theta)
        std = np.maximum(problem.channel_rms(residuals), 1e-6)
    problem = _Problem(base, names, segments, n_rec, config, std)
    residuals, p = problem.solve(theta)
    jac = problem.full_jacobian(theta, p)
    dof = max(len(residuals) - jac.shape[1], 1)
    scale = float(residuals @ residuals) / dof
    lag = max(1, int(config.autocorrelation_lag * config.rate))
    per_channel = residuals.reshape(-1, problem.n_ch)
    tau = max(autocorrelation_time(per_channel[:, i], lag) for i in range(problem.n_ch))
    cov = np.linalg.pinv(jac.T @ jac) * scale * tau
    n = len(names)
    at_bound = np.isclose(theta[:n], low, atol=1e-3) | np.isclose(theta[:n], high, atol=1e-3)
    sv = np.linalg.svd(jac[:, :n], compute_uv=False) if names else np.zeros(0)
    return VehicleFit(names, theta, cov, p, residuals, problem, at_bound, tau, sv)


def verdicts(fit: VehicleFit, config: IdentifyConfig) -> list[ParameterEstimate]:
    n = len(fit.names)
    cov = fit.covariance[:n, :n]
    sigma = np.sqrt(np.maximum(np.diag(cov), 0.0))
    corr = cov / np.outer(sigma, sigma) if n else cov
    vehicle = fit.problem.vehicle(fit.theta)
    out = []
    for i, name in enumerate(fit.names):
        value = getattr(vehicle, name)
        half = Z95 * sigma[i]
        lower, upper = value * math.exp(-half), value * math.exp(half)
        rel = 0.5 * (upper - lower) / value
        if fit.at_bound[i]:
            reason = (f"the fit ran to its search bound ({value:.4g}, "
                      f"{config.bounds[0]:g}-{config.bounds[1]:g} x base)")
        elif not math.isfinite(rel) or rel > config.max_relative_ci:
            reason = (f"95 % interval +-{100 * rel:.0f} % is wider than "
                      f"+-{100 * config.max_relative_ci:.0f} %")
        else:
            reason = ""
        partner, rho = "", math.nan
        if n > 1:
            others = [j for j in range(n) if j != i]
            j = max(others, key=lambda k: abs(corr[i, k]))
            partner, rho = fit.names[j], float(corr[i, j])
        out.append(ParameterEstimate(name, FIELD_SPECS[name].unit, value, lower, upper,
                                     getattr(fit.problem.base, name), not reason, reason,
                                     partner, rho))
    return out


def unexcited(base: VehicleParams, names: Sequence[str], segments: list[Segment],
               config: IdentifyConfig) -> list[ParameterEstimate]:
    best = max((s.excitation for s in segments), default=math.nan)
    if segments:
        reason = (f"too little excitation: no segment reaches std(V gyro_z) >= "
                  f"{config.min_excitation:g} m/s^2 (best {best:.3f} m/s^2)")
    else:
        reason = (f"no driving segment of >= {config.min_segment:g} s at >= "
                  f"{config.min_speed:g} m/s (slower, the tyres barely slip: a yard turn "
                  f"follows the kinematic single track r = V tan(delta) / L whatever the "
                  f"cornering stiffness; drive lane changes or a 30 m circle at 30-50 km/h)")
    return [ParameterEstimate(n, FIELD_SPECS[n].unit, math.nan, math.nan, math.nan,
                              getattr(base, n), False, reason) for n in names]


def _trace(fit: VehicleFit, segments: list[FitSegment]) -> FitTrace:
    """Measured and fitted channels; residual = w (z - model), so model = z - residual / w."""
    problem = fit.problem
    res = fit.residuals.reshape(-1, problem.n_ch) / problem.weights
    gap = np.full((1, problem.n_ch), math.nan)
    ts, measured, fitted, row = [], [], [], 0
    for seg in segments:
        n = len(seg.t)
        ts += [seg.t, [math.nan]]
        measured += [seg.z, gap]
        fitted += [seg.z - res[row:row + n], gap]
        row += n
    return FitTrace(problem.config.channels, np.concatenate(ts), np.vstack(measured),
                    np.vstack(fitted))


def fill_result(result: IdentificationResult, fit: VehicleFit,
                estimates: list[ParameterEstimate], dropped: list[ParameterEstimate],
                used: list[FitSegment]) -> None:
    """Put ``fit`` into ``result``: parameters in field order, vehicle, nuisance, trace."""
    order = {n: i for i, n in enumerate(FIELD_NAMES)}
    result.parameters = sorted(estimates + dropped, key=lambda p: order[p.name])
    result.vehicle = fit.problem.vehicle(fit.theta)
    n = len(fit.names)
    sigma = np.sqrt(np.maximum(np.diag(fit.covariance), 0.0))
    names = ["load_transfer_height"] + fit.problem.linear_parameter_names()
    values = np.r_[fit.theta[n:], fit.nuisance]
    result.nuisance = {name: (float(v), float(s)) for name, v, s in
                       zip(names, values, sigma[n:])}
    result.channel_rms = dict(zip(fit.problem.config.channels,
                                  map(float, fit.problem.channel_rms(fit.residuals))))
    result.singular_values = fit.singular_values
    result.autocorrelation_time = fit.tau
    result.trace = _trace(fit, used)
