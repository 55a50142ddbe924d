"""Continuous 3-DOF model against closed forms of the paper's Eqs. (10)-(15) and its facts.

The closed forms below were derived by hand from the mass-matrix form of MODEL.md for a general
roll-yaw product of inertia I_xz (the paper prints them with I_xz and then sets it to 0). With
H = m_s h_s and D = m I I_phi - I H^2 - m I_xz^2 (the paper's denominator with opposite sign):
the roll row follows from eliminating beta' and r' from the lateral and yaw equations, then
beta' = (k_1 x + H phi'') / (m V) and r' = (k_2 x + I_xz phi'') / I.
"""

import math

import numpy as np
import pytest

from roll_predictor.model.manoeuvres import lane_change, lobe_peaks, sine_lane_change_steer
from roll_predictor.model.vehicle import GRAVITY, PRESETS
from roll_predictor.model.yaw_roll import (
    BETA,
    COUPLING_NAMES,
    PHI,
    PHI_DOT,
    STATE_NAMES,
    R,
    continuous_matrices,
    coupling_terms,
    eigenvalues,
    lateral_acceleration_row,
    steady_roll_gradient,
    steady_state,
)

V = 33.333  # 120 km/h, the speed of the paper's Figs. 4-8
LOADED, UNLOADED = PRESETS['paper_loaded'], PRESETS['paper_unloaded']


def closed_form(p, V):
    """Return A (4x4), B (4,) typed in from Eqs. (10)-(15), generalised to any I_xz.

    Iz is the paper's yaw inertia I.
    """
    m, ms, hs, g = p.mass, p.sprung_mass, p.roll_moment_arm, GRAVITY
    Iz, Iphi, Ixz = p.yaw_inertia, p.roll_inertia, p.roll_yaw_product_of_inertia
    Kf, Kr, lf, lr = (p.front_cornering_stiffness, p.rear_cornering_stiffness,
                      p.cg_to_front_axle, p.cg_to_rear_axle)
    Kphi, Cphi, ef, er = p.roll_stiffness, p.roll_damping, p.front_roll_steer, p.rear_roll_steer
    D = m * Iz * Iphi - Iz * (ms * hs) ** 2 - m * Ixz ** 2

    a_beta_beta = -2 * ((Kf + Kr) * (Iz * Iphi - Ixz**2)
                        + ms * hs * Ixz * (lf * Kf - lr * Kr)) / (V * D)
    a_beta_r = -1 - 2 * ((lf * Kf - lr * Kr) * (Iz * Iphi - Ixz**2)
                         + ms * hs * Ixz * (lf**2 * Kf + lr**2 * Kr)) / (V**2 * D)
    a_beta_phidot = -ms * hs * Iz * Cphi / (V * D)  # Eq. (10)
    a_beta_phi = (-ms * hs * Iz * (Kphi - ms * g * hs)  # Eq. (11)
                  + 2 * (Kf * ef + Kr * er) * (Iz * Iphi - Ixz**2)
                  + 2 * ms * hs * Ixz * (lf * Kf * ef - lr * Kr * er)) / (V * D)

    a_r_beta = -2 * ((lf * Kf - lr * Kr) * (m * Iphi - (ms * hs) ** 2)
                     + Ixz * ms * hs * (Kf + Kr)) / D
    a_r_r = -2 * ((lf**2 * Kf + lr**2 * Kr) * (m * Iphi - (ms * hs) ** 2)
                  + Ixz * ms * hs * (lf * Kf - lr * Kr)) / (V * D)
    a_r_phidot = -Ixz * m * Cphi / D  # Eq. (12)
    a_r_phi = (2 * (lf * Kf * ef - lr * Kr * er) * (m * Iphi - (ms * hs) ** 2)  # Eq. (13)
               - Ixz * m * (Kphi - ms * g * hs)
               + 2 * Ixz * ms * hs * (Kf * ef + Kr * er)) / D

    a_phi_beta = -2 * (ms * hs * Iz * (Kf + Kr) + Ixz * m * (lf * Kf - lr * Kr)) / D  # Eq. (14)
    a_phi_r = -2 * (ms * hs * Iz * (lf * Kf - lr * Kr)  # Eq. (15)
                    + Ixz * m * (lf**2 * Kf + lr**2 * Kr)) / (V * D)
    a_phi_phidot = -m * Iz * Cphi / D
    a_phi_phi = (-m * Iz * (Kphi - ms * g * hs) + 2 * ms * hs * Iz * (Kf * ef + Kr * er)
                 + 2 * Ixz * m * (lf * Kf * ef - lr * Kr * er)) / D

    b_beta = 2 * Kf * (Iz * Iphi - Ixz**2 + ms * hs * Ixz * lf) / (V * D)
    b_r = 2 * Kf * (lf * (m * Iphi - (ms * hs) ** 2) + Ixz * ms * hs) / D
    b_phi = 2 * Kf * (ms * hs * Iz + Ixz * m * lf) / D
    A = np.array([[a_beta_beta, a_beta_r, a_beta_phidot, a_beta_phi],
                  [a_r_beta, a_r_r, a_r_phidot, a_r_phi],
                  [a_phi_beta, a_phi_r, a_phi_phidot, a_phi_phi],
                  [0.0, 0.0, 1.0, 0.0]])
    return A, np.array([b_beta, b_r, b_phi, 0.0])


def no_roll_steer(p, **changes):
    return p.with_values(**{'front_roll_steer': 0.0, 'rear_roll_steer': 0.0, **changes})


CASES = {
    'loaded, I_xz = 0': LOADED,
    'unloaded, I_xz = 0': UNLOADED,
    'loaded, I_xz = 2500, odd roll steer': LOADED.with_values(
        roll_yaw_product_of_inertia=2500.0, front_roll_steer=-0.07, rear_roll_steer=0.13),
    'unloaded, I_xz = -1800, odd roll steer': UNLOADED.with_values(
        roll_yaw_product_of_inertia=-1800.0, front_roll_steer=0.05, rear_roll_steer=0.2,
        sprung_mass=4000.0),
}


@pytest.mark.parametrize('case', sorted(CASES))
@pytest.mark.parametrize('speed', [8.0, V])
def test_matrices_match_closed_forms(case, speed):
    a, b = continuous_matrices(CASES[case], speed)
    a_ref, b_ref = closed_form(CASES[case], speed)
    scale = np.abs(a_ref).max()
    np.testing.assert_allclose(a, a_ref, rtol=1e-9, atol=1e-12 * scale)
    np.testing.assert_allclose(b, b_ref, rtol=1e-9, atol=1e-12)


def test_closed_forms_see_i_xz():
    """The I_xz case is a real test: it moves the terms that are zero without it."""
    a0, _ = closed_form(LOADED, V)
    a1, _ = closed_form(CASES['loaded, I_xz = 2500, odd roll steer'], V)
    assert a0[R, PHI_DOT] == 0.0 and abs(a1[R, PHI_DOT]) > 1e-3


def test_coupling_terms_are_the_matrix_entries():
    a, b = continuous_matrices(LOADED, V)
    terms = coupling_terms(LOADED, V)
    assert tuple(terms) == COUPLING_NAMES
    assert terms['a_beta_phi_dot'] == a[BETA, PHI_DOT]
    assert terms['a_phi_r'] == a[PHI_DOT, R]
    assert terms['a_r_phi'] == a[R, PHI]
    assert terms['b_phi'] == b[PHI_DOT]
    assert STATE_NAMES == ('beta', 'r', 'phi_dot', 'phi')


def _term(p, name):
    return coupling_terms(p, V)[name]


def test_a_beta_phidot_proportional_to_minus_ms_hs_cphi():
    base = _term(LOADED, 'a_beta_phi_dot')
    assert base < 0.0
    assert _term(LOADED.with_values(roll_damping=2 * LOADED.roll_damping),
                 'a_beta_phi_dot') == pytest.approx(2 * base, rel=1e-12)
    hs = [0.3, 0.6, 0.9, 1.2]
    values = [_term(LOADED.with_values(roll_moment_arm=h), 'a_beta_phi_dot') for h in hs]
    assert all(np.diff(np.abs(values)) > 0)  # grows in magnitude with h_s


def test_a_beta_phi_zero_at_critical_roll_stiffness_without_roll_steer():
    p = no_roll_steer(LOADED)
    critical = p.sprung_mass * GRAVITY * p.roll_moment_arm
    # K_phi = m_s g h_s is invalid as a vehicle (statically unstable), so test the closed form
    # trend: a_beta_phi is linear in K_phi and its root is the critical stiffness.
    k = np.array([1.5, 2.0, 3.0]) * critical
    values = np.array([_term(p.with_values(roll_stiffness=float(x)), 'a_beta_phi') for x in k])
    slope, intercept = np.polyfit(k, values, 1)
    assert -intercept / slope == pytest.approx(critical, rel=1e-9)
    assert all(np.diff(np.abs(values)) > 0)  # |a_beta_phi| grows with K_phi
    hs = [0.3, 0.6, 0.9]
    by_hs = [_term(p.with_values(roll_moment_arm=h), 'a_beta_phi') for h in hs]
    assert all(np.diff(np.abs(by_hs)) > 0)  # ... and with h_s


def test_a_phi_beta_nonzero():
    assert abs(_term(LOADED, 'a_phi_beta')) > 1.0
    assert abs(_term(no_roll_steer(UNLOADED), 'a_phi_beta')) > 1.0


@pytest.mark.parametrize('p', [LOADED, UNLOADED])
def test_no_yaw_roll_coupling_without_roll_steer(p):
    a, _ = continuous_matrices(no_roll_steer(p), V)
    assert a[R, PHI] == 0.0 and a[R, PHI_DOT] == 0.0
    a_rs, _ = continuous_matrices(p, V)
    assert a_rs[R, PHI] != 0.0  # roll steer is what couples them


def test_a_phi_r_zero_at_neutral_steer_and_independent_of_roll_suspension():
    p = LOADED
    neutral = p.with_values(rear_cornering_stiffness=p.front_cornering_stiffness
                            * p.cg_to_front_axle / p.cg_to_rear_axle)
    base = _term(p, 'a_phi_r')
    assert abs(base) > 0.01
    assert abs(_term(neutral, 'a_phi_r')) < 1e-12 * abs(base)  # zero up to rounding
    for changed in (p.with_values(roll_stiffness=1.2 * p.roll_stiffness),
                    p.with_values(roll_damping=0.8 * p.roll_damping)):
        assert _term(changed, 'a_phi_r') == pytest.approx(base, rel=1e-12)
    assert _term(p.with_values(roll_moment_arm=0.5), 'a_phi_r') != pytest.approx(base, rel=0.1)


@pytest.mark.parametrize('name, degrees', [('paper_unloaded', 0.46), ('paper_loaded', 1.82)])
def test_steady_roll_gradient(name, degrees):
    p = PRESETS[name]
    mh = p.sprung_mass * p.roll_moment_arm
    closed = mh / (p.roll_stiffness - mh * GRAVITY)
    assert steady_roll_gradient(p) == pytest.approx(closed, rel=1e-12)
    assert math.degrees(closed) == pytest.approx(degrees, abs=0.005)
    for speed in (10.0, V):  # the dynamic model agrees, with roll steer, at any speed
        assert steady_state(p, speed).roll_gradient == pytest.approx(closed, rel=1e-9)


def test_steady_state_consistent_with_ay_row():
    ss = steady_state(LOADED, V)
    c, d = lateral_acceleration_row(LOADED, V)
    a, b = continuous_matrices(LOADED, V)
    x = -np.linalg.solve(a, b)
    assert c @ x + d == pytest.approx(ss.lateral_acceleration_gain, rel=1e-9)
    assert ss.understeer_gradient > 0.0  # both presets understeer


@pytest.mark.parametrize('name', sorted(PRESETS))
def test_eigenvalues_stable_5_to_40_mps(name):
    for speed in np.linspace(5.0, 40.0, 36):
        ev = eigenvalues(PRESETS[name], float(speed))
        assert ev.shape == (4,) and np.all(ev.real < 0.0), (speed, ev)


# ---------------------------------------------------------------- lane change, Figs. 5-8
# One sine steer (tuned on the nominal loaded truck: 3.6 m over 50 m) drives every variant.
STEER = sine_lane_change_steer(LOADED, V)


def _peaks(p, state):
    t, _, x = lane_change(p, V, STEER)
    return lobe_peaks(t, np.degrees(x[:, state]))


def _increasing(values):
    return all(np.diff(values) > 0)


def _decreasing(values):
    return all(np.diff(values) < 0)


def test_fig5_roll_peak_grows_with_hs_yaw_barely_changes():
    variants = [LOADED.with_values(roll_moment_arm=LOADED.roll_moment_arm + d)
                for d in (-0.3, 0.0, 0.3)]
    roll = [abs(_peaks(p, PHI).first) for p in variants]
    yaw = [abs(_peaks(p, R).first) for p in variants]
    assert _increasing(roll) and roll[-1] > 1.5 * roll[0]
    assert max(yaw) / min(yaw) < 1.1  # 18.8, 18.4, 17.8 deg/s


def test_fig6_roll_peak_falls_with_roll_stiffness_yaw_barely_changes():
    variants = [LOADED.with_values(roll_stiffness=f * LOADED.roll_stiffness)
                for f in (0.9, 1.0, 1.1)]
    roll = [abs(_peaks(p, PHI).first) for p in variants]
    yaw = [abs(_peaks(p, R).first) for p in variants]
    assert _decreasing(roll) and roll[0] > 1.2 * roll[-1]
    assert max(yaw) / min(yaw) < 1.02


#: Roll steer toward more roll understeer (Fig. 7 front: more negative; Fig. 8 rear: more
#: positive), the other axle without roll steer.
FRONT = [no_roll_steer(LOADED, front_roll_steer=e) for e in (0.2, 0.1, 0.0, -0.1, -0.2)]
REAR = [no_roll_steer(LOADED, rear_roll_steer=e) for e in (-0.2, -0.1, 0.0, 0.1, 0.2)]


@pytest.mark.parametrize('state', [BETA, R, PHI], ids=STATE_NAMES[:2] + ('phi',))
def test_fig7_front_roll_understeer(state):
    peaks = [_peaks(p, state) for p in FRONT]
    assert _decreasing([abs(k.first) for k in peaks])  # lower first peak
    assert _increasing([abs(k.second) for k in peaks])  # higher second peak
    assert _decreasing([k.t_cross for k in peaks])  # less phase delay


@pytest.mark.parametrize('state', [BETA, R, PHI], ids=STATE_NAMES[:2] + ('phi',))
def test_fig8_rear_roll_understeer_second_peak_and_phase(state):
    peaks = [_peaks(p, state) for p in REAR]
    assert _increasing([abs(k.second) for k in peaks])
    assert _decreasing([k.t_cross for k in peaks])


@pytest.mark.parametrize('state', [BETA, R], ids=STATE_NAMES[:2])
def test_fig8_rear_roll_understeer_lowers_first_slip_and_yaw_peak(state):
    assert _decreasing([abs(_peaks(p, state).first) for p in REAR])


@pytest.mark.xfail(strict=True, reason=(
    'paper Fig. 8: more rear roll understeer lowers the first roll peak; the linear model as '
    'written raises it (loaded, eps_r -0.2 .. +0.2: 4.85, 4.94, 5.03, 5.13, 5.23 deg), because '
    'the extra rear lateral force in phase with roll adds lateral acceleration'))
def test_fig8_rear_roll_understeer_lowers_first_roll_peak():
    assert _decreasing([abs(_peaks(p, PHI).first) for p in REAR])
