"""Online adaptation of the configured truck's roll parameters: the learner.

What the data determine. The roll equation with what an IMU on the sprung mass measures
(MODEL.md; ``acc_y = a_y + g phi - h_imu phi''`` + bias, ``gyro_x = phi'`` + bias) is::

    theta acc_y = K_phi phi + C_phi phi' + (I_phi - theta h_imu) phi''      (theta = m_s h_s)

It is homogeneous: roll rate and lateral specific force alone fix only the ratios

    G = theta / K_phi        (roll per lateral specific force [rad/(m/s²)]; per lateral
                              acceleration: m_s h_s / (K_phi - m_s g h_s) = G / (1 - g G))
    c = C_phi / K_phi        [s]
    i = (I_phi - theta h_imu) / K_phi   [s²]  (1 / roll-mode frequency²)

no tyre model and no speed enter. The learner adapts the *configured* vehicle through three
log-multipliers ``p = [u, v, w]``: ``h_s = h0 e^u``, ``K_phi = K0 e^v``, ``C_phi = C0 e^w``, with
the sprung body's own inertia kept (``I_phi = I0 - m_s h0² + m_s h_s²``, a higher CG raises the
inertia about the roll axis). ``G`` moves with ``u - v``, ``c`` with ``w - v``, and ``i`` mostly
with ``v``: the roll-mode frequency tells roll stiffness from CG height where the driving excites
it; where it does not, the Gaussian priors (``arm_prior_std``, ``stiffness_prior_std``,
``damping_prior_std``, relative) split a roll-gradient correction between them, and their
uncertainty stays. An effective roll gradient of a cab on its own suspension plus the frame, as
a cab-mounted IMU sees it, is absorbed the same way (mostly as a softer roll stiffness).

Estimation: both sides are band-passed (:class:`.gated_signals.GatedSignals`: a band-pass
removing biases and a constant bank, and the excitation gate). Every ``sample_period`` an
excited sample adds one row to the normal equations of the regression (when the gate opens, also
the eligible samples of the ``excitation_window`` before: the gate's RMS lags the turn entry it
detects, and the entry is what shows the roll gradient), *linear* in ``q = [G, c, i]``,

    phi_bp = G (a_bp + g_c phi_bp) - c phi'_bp - i phi''_bp + n_g s_g + n_a s_a

(``g_c = g`` for a gravity-compensated IMU, else 0; ``n_g s_g``, ``n_a s_a`` the start-up
transients of the band-pass, marginalised out), with exponential forgetting
(``forgetting_time``) while excited. The posterior of ``p`` (Gaussian priors times this
likelihood through ``q(p)``) is found by warm-started Gauss-Newton steps; its covariance is the
inverse Hessian. The noise of one sample is the regression's residual variance at the estimate
(floor ``roll_noise_std``), so the learner's confidence follows how well the one-mode roll model
fits this truck. Without excitation nothing is added and nothing is forgotten: the estimate
neither drifts nor changes its uncertainty on a straight.

No rclpy here; :class:`.adaptation.Adaptation` feeds it through ``update``, ``restart``,
``excited``, ``updates``, ``settled``, ``rejected``, ``vehicle()``, ``roll_moment_std`` and the
reported ``roll_moment_arm`` with its standard deviation.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from ..estimation.measurement import ImuMounting, Mounting
from ..model.vehicle import GRAVITY, VehicleParams
from .gated_signals import GatedSignals
from .settings import LoadEstimationConfig

#: Largest factor [-] by which the learner moves h_s, K_phi or C_phi from the configured value
#: (a factor 4 in each allows roll gradients ~10x the configured one, far beyond the presets' 4x).
MAX_FACTOR = 4.0
#: Smallest K_phi / (m_s g h_s) the learner allows (a statically stable body with margin).
MIN_STABILITY = 1.2


def gradient(moment: float, stiffness: float) -> float:
    """Roll gradient [rad/(m/s²)] of roll moment ``m_s h_s`` [kg m] and ``K_phi`` [N m/rad]."""
    return moment / (stiffness - moment * GRAVITY)


def roll_gradient(vehicle: VehicleParams) -> float:
    """Steady-state roll gradient ``m_s h_s / (K_phi - m_s g h_s)`` [rad/(m/s²)]."""
    return gradient(vehicle.sprung_mass * vehicle.roll_moment_arm, vehicle.roll_stiffness)


def moved(fed: np.ndarray, fed_std: float, p: np.ndarray, cov: np.ndarray, std: float,
          hysteresis: float) -> bool:
    """Whether the posterior ``N(p, cov)`` has moved away from the fed-back ``fed``.

    Moved: more than ``hysteresis`` standard deviations from it (Mahalanobis distance of the
    log-multipliers under ``cov``), or the log roll gradient's standard deviation ``std`` at
    most half of ``fed_std``, its value when ``fed`` was fed (the data have since told the
    gradient twice as well; infinite: nothing fed yet).
    """
    if not std > 0.5 * fed_std:
        return True
    move = p - fed
    return float(move @ np.linalg.solve(cov, move)) > hysteresis * hysteresis


class RollAdaptation:
    """Posterior of the log-multipliers of h_s, K_phi and C_phi of the configured vehicle.

    Call :meth:`update` once per accepted filter step with the raw roll rate and lateral
    specific force (vehicle frame).
    """

    #: Prior standard deviations of the start-up gyro [rad/s] and accelerometer [m/s²] steps.
    _STEP_STD = (0.01, 0.3)
    #: Gauss-Newton iterations of the posterior per learned sample (warm-started).
    _ITERATIONS = 3
    #: Step halvings before a Gauss-Newton step that does not lower the cost is dropped.
    _HALVINGS = 6

    def __init__(self, config: LoadEstimationConfig, vehicle: VehicleParams,
                 mounting: ImuMounting = ImuMounting()) -> None:
        if not mounting.has_roll_rate:
            raise ValueError("load_estimation.enabled = true needs a roll-rate gyro (imu."
                             "mounting 'body' or 'gravity_compensated'), not 'chassis'")
        self.config = config
        self.mounting = mounting
        self.base = mounting.roll_model(vehicle)  # the roll the IMU's body shows (a cab's too)
        self.lever_arm = mounting.lever_arm
        self.gravity_in_x = GRAVITY if mounting.kind is Mounting.GRAVITY_COMPENSATED else 0.0
        self._own_inertia = (vehicle.roll_inertia
                             - vehicle.sprung_mass * vehicle.roll_moment_arm ** 2)
        self._prior_info = 1.0 / np.square([config.arm_prior_std, config.stiffness_prior_std,
                                            config.damping_prior_std])
        self._prior_matrix = np.diag(self._prior_info)
        # n_a is G times the accelerometer step, and G = theta / K_phi < 1 / g (stability)
        self._nuisance_info = 1.0 / np.square([self._STEP_STD[0], self._STEP_STD[1] / GRAVITY])
        self.p = np.zeros(3)
        self.P = np.diag(1.0 / self._prior_info)
        arm = vehicle.roll_moment_arm
        bound = math.log(MAX_FACTOR)
        # the configured h_s stays reachable: a bound that excluded it would move h_s at the
        # first step, whatever the data say
        self._lower = np.array([max(-bound, min(0.0, math.log(config.min_roll_moment_arm / arm))),
                                -bound, -bound])
        self._upper = np.array([min(bound, max(0.0, math.log(config.max_roll_moment_arm / arm))),
                                bound, bound])
        # sufficient statistics of the regression phi_bp = [G, c, i, n_g, n_a] . row
        self._xx = np.zeros((5, 5))
        self._xy = np.zeros(5)
        self._yy = 0.0
        self._count = 0.0
        self.signals = GatedSignals(config)
        #: Eligible, not yet excited samples of the last ``excitation_window`` (:meth:`update`)
        self._onset: deque[tuple[np.ndarray, float]] = deque(
            maxlen=max(1, round(config.excitation_window / config.sample_period)))
        self.updates = 0
        self.residual_std = math.nan
        #: Whether the data have rejected the configured roll gradient (:meth:`_test_configured`)
        self.rejected = False
        #: ``p`` fed back (:meth:`significant_p`) and the log-gradient std then (:meth:`_feed`)
        self._fed_p = np.zeros(3)
        self._fed_std = math.inf
        #: Whether ``_fed_p`` is the rejection's, fed in the running episode (:meth:`_settle`)
        self.provisional = False
        self._episode = False  # learned since the last :meth:`_settle`
        self._summarise()

    # ----------------------------------------------------------------------- parameters
    def _values(self, p: np.ndarray) -> tuple[float, float, float, float]:
        """``(h_s [m], K_phi [N m/rad], C_phi [N m s/rad], I_phi [kg m²])`` at ``p``."""
        v = self.base
        h = v.roll_moment_arm * math.exp(p[0])
        return (h, v.roll_stiffness * math.exp(p[1]), v.roll_damping * math.exp(p[2]),
                self._own_inertia + v.sprung_mass * h * h)

    def _ratios(self, p: np.ndarray) -> tuple[np.ndarray, float, float]:
        """``q = [G, c, i]`` at ``p``, with h_s [m] and K_phi [N m/rad] there."""
        h, k, c, inertia = self._values(p)
        ms = self.base.sprung_mass
        return np.array([ms * h / k, c / k, (inertia - ms * h * self.lever_arm) / k]), h, k

    def ratios(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``q = [G, c, i]`` at ``p`` and its Jacobian ``dq/dp`` (3 x 3)."""
        q, h, k = self._ratios(p)
        ms = self.base.sprung_mass
        jac = np.array([[q[0], -q[0], 0.0],
                        [0.0, -q[1], q[1]],
                        [(2.0 * ms * h * h - ms * h * self.lever_arm) / k, -q[2], 0.0]])
        return q, jac

    def vehicle(self) -> VehicleParams:
        """Return the configured vehicle with the learned h_s, K_phi, C_phi (and I_phi).

        Only the part of the learned change that the data show: :meth:`significant_p`.
        """
        h, k, c, i = self._significant
        return self.mounting.frame_model(self.base.with_values(
            roll_moment_arm=h, roll_stiffness=k, roll_damping=c, roll_inertia=i))

    @property
    def significant_p(self) -> np.ndarray:
        """Return the ``p`` fed back: 0 (the configured vehicle) until :attr:`rejected`.

        From then on the posterior mode at the rejection (:meth:`_feed`), replaced by the mode
        at the end of that excitation episode, and at the end of a later one only where the
        posterior has moved away from it by more than its uncertainty (:meth:`_settle`).
        """
        return self._fed_p

    def _test_configured(self) -> None:
        """Reject the configured roll gradient for good once the data show it is wrong.

        Rejected: the learned gradient is more than ``significance`` of its standard
        deviations from it.
        On a correctly configured truck the learned gradient scatters within its uncertainty (a
        few per cent on the unloaded truck, whose roll is small), and feeding that scatter back
        costs the filter accuracy it had; a wrong configured gradient is many standard
        deviations away once learned. Once rejected the learned vehicle stays, also where its
        distance to the configured gradient is near the threshold (a 20 % error on the
        unloaded truck): going back and forth would rebuild the filter every time.

        The test is of one sample, repeated on every excited one: not a test of the drive. On a
        correctly configured truck the learned gradient wanders within 1-2 of its standard
        deviations (0.3-1 %, within 1.5 % of the configured gradient), so a long drive rejects
        it within minutes. A sequential test of the whole drive (a Bayes factor bounded by
        Ville's inequality) rejected it rarely but the mismatched trucks 15 s later, too late
        for their first turns (docs/load_estimation.md); the test stays, and :meth:`_feed`
        makes a false rejection cheap.
        """
        if not self.rejected:
            self.rejected = (abs(self._log_gradient(self.p))
                             > self.config.significance * self.log_gradient_std)

    def _feed(self) -> None:
        """Feed the posterior mode at once where the data have just taught much.

        At the rejection of the configured gradient (the filter is then known to run on a
        wrong one), and where the gradient's standard deviation has halved since the fed one
        (a wrongly configured truck's first minutes, when each turn teaches much: without it
        the fed vehicle would trail the converging posterior, and a long excitation episode,
        e.g. turns from rest one after another, would hold the rejection's value). Such a
        feed is :attr:`provisional` until the episode ends (:meth:`_settle`).
        """
        std = self._log_gradient_std
        if self.rejected and not std > 0.5 * self._fed_std:
            self._fed_p, self._fed_std = self.p.copy(), std
            self.provisional = True

    def _settle(self) -> None:
        """At the end of an excitation episode, choose the ``p`` fed back from then on.

        The posterior mode once the episode's evidence is in (the gate has closed, or the
        signals restart; without excitation the posterior does not change, so this is its
        mode at the episode's last excited sample), where :meth:`_feed` fed a provisional
        one, or where the posterior has moved from the fed one by more than ``hysteresis``
        standard deviations (:func:`moved`: Mahalanobis distance under the posterior
        covariance, or the gradient's standard deviation halved).

        Why at the end of the episode: a change decided on one sample happens where the
        learned gradient crosses the threshold, at an extreme of its wander within the turn
        (a turn entry teaches the gradient before its steady part has corrected it), and the
        hysteresis would hold that extreme; and an excursion within a turn that the turn's
        end takes back is no change at all. On a correctly configured truck the learned h_s
        and K_phi wander along a line of nearly constant gradient (h_s by ±10 % over 30
        minutes, the gradient within 1.5 %) and the gradient within 1-2 of its standard
        deviations: fed back every ``update_period`` when it changed by 1 %, each change a
        filter rebuild, this rebuilt the filter every few seconds for noise.
        """
        if not self._episode:
            return
        self._episode = False
        if self.provisional or (self.rejected and moved(
                self._fed_p, self._fed_std, self.p, self.P, self._log_gradient_std,
                self.config.hysteresis)):
            self.provisional = False
            self._fed_p, self._fed_std = self.p.copy(), self._log_gradient_std
            self._significant = self._values(self._fed_p)

    def _log_gradient(self, p: np.ndarray) -> float:
        """``ln`` of the roll gradient per lateral acceleration at ``p`` over the configured."""
        h, k, _, _ = self._values(p)
        return math.log(gradient(self.base.sprung_mass * h, k) / roll_gradient(self.base))

    # ----------------------------------------------------------------------- per step
    def restart(self) -> None:
        """Signal break (filter reset or gap): restart the signal filters, keep the estimate.

        The start-up transients of the old band-pass run are marginalised out of the data; a
        the episode has ended (:meth:`_settle`).
        """
        self._settle()
        self.signals.restart()
        self._onset.clear()
        self._xx[:3, :3], self._xy[:3] = self._marginal()
        self._xx[3:, :] = self._xx[:, 3:] = 0.0
        self._xy[3:] = 0.0

    def update(self, dt: float, roll_rate: float, lateral_accel: float, yaw_rate: float,
               speed: float, ltr: float = 0.0) -> bool:
        """Feed one step; return whether the parameters were learned.

        ``dt`` [s] since the previous step, gyro_x [rad/s], acc_y [m/s²] and gyro_z [rad/s]
        (vehicle frame, raw), speed [m/s] and the filter's LTR.
        """
        bp = self.signals.step(self.config, dt, roll_rate, lateral_accel, yaw_rate, speed, ltr)
        if bp is None:  # between sample instants
            return False
        sample = self._sample(bp)
        if not self.signals.excited:
            self._settle()
            if self.signals.eligible:
                self._onset.append(sample)
            else:
                self._onset.clear()
            return False
        while self._onset:
            self._accumulate(*self._onset.popleft())
        self._accumulate(*sample)
        self._solve()
        self._summarise()
        self.updates += 1
        self._episode = True
        return True

    def _summarise(self) -> None:
        """Test the configured gradient at the new ``p``, ``P``; the outputs read every step."""
        h, k, _, _ = self._values(self.p)
        moment = self.base.sprung_mass * h
        stiff = k - moment * GRAVITY
        jac = np.array([1.0 + moment * GRAVITY / stiff, -k / stiff, 0.0])
        self._log_gradient_std = math.sqrt(max(float(jac @ self.P @ jac), 0.0))
        self._test_configured()
        self._feed()
        self._significant = self._values(self.significant_p)

    def _sample(self, bp: np.ndarray) -> tuple[np.ndarray, float]:
        """One regression sample ``(row, phi_bp)`` (``bp`` rows/columns as ``BandPass.step``)."""
        phi, rate, acc = (float(x) for x in bp[1:, 0])
        row = np.array([float(bp[2, 1]) + self.gravity_in_x * phi, -rate, -acc,
                        float(bp[1, 2]), float(bp[2, 2])])  # last two: start-up step responses
        return row, phi

    def _accumulate(self, row: np.ndarray, phi: float) -> None:
        """Add one regression sample, forgetting."""
        keep = math.exp(-self.config.sample_period / self.config.forgetting_time)
        self._xx = keep * self._xx + np.outer(row, row)
        self._xy = keep * self._xy + phi * row
        self._yy = keep * self._yy + phi * phi
        self._count = keep * self._count + 1.0

    def _marginal(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the normal equations of ``[G, c, i]``, start-up nuisances marginalised out."""
        xx, xy = self._xx, self._xy
        nn = xx[3:, 3:] + np.diag(self._nuisance_info * self._noise_var())
        solve = np.linalg.solve(nn, np.column_stack([xx[3:, :3], xy[3:]]))
        return xx[:3, :3] - xx[:3, 3:] @ solve[:, :3], xy[:3] - xx[:3, 3:] @ solve[:, 3]

    def _noise_var(self) -> float:
        """Variance [rad²] of one regression sample's error (floor ``roll_noise_std``)."""
        floor = self.config.roll_noise_std ** 2
        return floor if not math.isfinite(self.residual_std) else max(floor,
                                                                       self.residual_std ** 2)

    def _solve(self) -> None:
        """Posterior mode and covariance of ``p``: damped Gauss-Newton on prior plus data.

        ``-log posterior = 1/2 p' S0^-1 p + 1/2 (q(p)' A q(p) - 2 b' q(p)) / s²`` with the
        marginal normal equations ``A q = b`` and ``s²`` the residual variance, divided by
        the samples per independent one (band-limited data: ``2 band_high sample_period``).
        A step that does not lower it is halved (at most :data:`_HALVINGS` times, else not
        taken): the posterior of a one-mode fit to a truck with a second roll mode (a cab) can
        have a second, distant mode (h_s at its bound, K_phi doubled), and full Gauss-Newton
        steps from the warm start jumped between the two.
        """
        a, b = self._marginal()
        independent = min(1.0, 2.0 * self.config.band_high * self.config.sample_period)
        p = self.p.copy()
        for _ in range(self._ITERATIONS):
            q, jac = self.ratios(p)
            resid = self._yy - 2.0 * float(self._xy[:3] @ q) + float(q @ self._xx[:3, :3] @ q)
            self.residual_std = math.sqrt(max(resid, 0.0) / max(self._count, 1.0))
            scale = independent / self._noise_var()
            info = self._prior_matrix + scale * jac.T @ a @ jac
            grad = self._prior_info * p + scale * jac.T @ (a @ q - b)
            step, cost = np.linalg.solve(info, grad), self._cost(p, a, b, scale)
            for _ in range(self._HALVINGS):
                trial = self._project(p - step)
                if self._cost(trial, a, b, scale) <= cost:
                    p = trial
                    break
                step = 0.5 * step
        self.p = p
        self.P = np.linalg.inv(info)

    def _cost(self, p: np.ndarray, a: np.ndarray, b: np.ndarray, scale: float) -> float:
        """Negative log posterior of ``p`` (up to a constant), see :meth:`_solve`."""
        q = self._ratios(p)[0]
        return 0.5 * float(self._prior_info @ (p * p)) + 0.5 * scale * float(q @ a @ q
                                                                            - 2.0 * b @ q)

    def _project(self, p: np.ndarray) -> np.ndarray:
        """``p`` within the bounds and statically stable (``K_phi >= MIN_STABILITY m_s g h_s``)."""
        p = np.minimum(np.maximum(p, self._lower), self._upper)
        h, k, _, _ = self._values(p)
        floor = MIN_STABILITY * self.base.sprung_mass * GRAVITY * h
        if k < floor:
            p[1] = math.log(floor / self.base.roll_stiffness)
        return p

    # ----------------------------------------------------------------------- outputs
    @property
    def excited(self) -> bool:
        """Whether the latest step was excited enough to learn from."""
        return self.signals.excited

    @property
    def holding(self) -> str:
        """Why the latest step taught nothing ('' when excited: :meth:`GatedSignals.holding`)."""
        return self.signals.holding(self.config)

    @property
    def log_gradient_std(self) -> float:
        """Standard deviation of ``ln`` of the roll gradient per lateral acceleration."""
        return self._log_gradient_std

    @property
    def roll_moment_std(self) -> float:
        """Roll-moment standard deviation [kg m] with the same roll error as the gradient's.

        ``m_s h_s`` times the relative standard deviation of the roll gradient: what the filter
        and the prediction take as the uncertain roll moment
        (:func:`roll_predictor.estimator.roll_moment_noise_psd`), once the learned vehicle is
        fed back (:attr:`rejected`). Before, the configured vehicle is used as configured, as
        with learning off: the prior's wide uncertainty made the filter lean on the gravity
        term of the specific force and cost 10-18 % of roll RMSE on the correctly configured
        loaded truck in short manoeuvres (docs/load_estimation.md).
        """
        if not self.rejected:
            return 0.0
        return self.base.sprung_mass * self._significant[0] * self.log_gradient_std

    @property
    def settled(self) -> bool:
        """Whether the roll gradient is known to ``checkpoint_std`` / h_s (relative)."""
        return self.log_gradient_std <= self.config.checkpoint_std / self.base.roll_moment_arm

    @property
    def roll_moment_arm(self) -> float:
        """Learned h_s [m] (fed back: :meth:`significant_p`)."""
        return self._significant[0]

    @property
    def roll_moment_arm_std(self) -> float:
        """Standard deviation of h_s [m] (linearised)."""
        return self.roll_moment_arm * math.sqrt(self.P[0, 0])

    @property
    def roll_stiffness(self) -> float:
        """Learned K_phi [N m/rad] (fed back: :meth:`significant_p`)."""
        return self._significant[1]

    @property
    def roll_gradient(self) -> float:
        """Learned roll gradient per lateral acceleration [rad/(m/s²)]."""
        return roll_gradient(self.vehicle())


Learner = RollAdaptation


def make_learner(config: LoadEstimationConfig, vehicle: VehicleParams,
                 mounting: ImuMounting = ImuMounting()) -> Learner | None:
    """Make the learner of ``vehicle``'s roll parameters; None when disabled."""
    if not config.enabled:
        return None
    return RollAdaptation(config, vehicle, mounting)
