"""The small pure functions of gearcore.model.mesh, gearcore.model.motor and gearcore.model.friction.

Expected values are derived by hand from MODEL.md sections 4-9, not from the code.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gearcore import GearboxParams
from gearcore.model.friction import friction_moments
from gearcore.model.mesh import (backlash_force, error_shape, load_sharing, mean_stiffness, mesh_position,
                                 mesh_stiffness, pitting_depth, pitting_window, single_contact_pulse,
                                 tooth_error, tooth_errors)
from gearcore.model.motor import breakdown_slip, kloss_torque, operating_speed

A_K, B_K, C_K = 0.25, 0.35, 0.65  # MODEL.md 13 defaults
C, G = 2.0e9, 0.4
Z1 = 20
NO_PITS = np.zeros((0, 4))


def _healthy(z1=Z1):
    return np.ones(z1)


# ---------------------------------------------------------------------------
# mesh_position (MODEL.md 3)
# ---------------------------------------------------------------------------
def test_mesh_position_hand_values():
    step = 2 * math.pi / Z1  # one mesh period of pinion angle
    tau, i = mesh_position(0.0, Z1)
    assert (tau, i) == (0.0, 0)
    tau, i = mesh_position(2.25 * step, Z1)
    assert_allclose(tau, 0.25, atol=1e-12)
    assert i == 2
    tau, i = mesh_position((Z1 + 3.5) * step, Z1)  # second revolution: tooth numbers wrap
    assert_allclose(tau, 0.5, atol=1e-9)
    assert i == 3


def test_mesh_position_just_below_integer_stays_in_range():
    tau, i = mesh_position(np.nextafter(5 * 2 * math.pi / Z1, 0.0), Z1)
    assert 0.0 <= tau < 1.0
    assert i in (4, 5)


# ---------------------------------------------------------------------------
# single_contact_pulse h(tau) (MODEL.md 5)
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("tau, h", [
    (0.0, 0.0), (0.2, 0.0), (0.25, 0.0),   # double contact before a_k
    (0.3, 0.5),                            # half way up the ramp a_k..b_k
    (0.35, 1.0), (0.5, 1.0), (0.6, 1.0),   # single contact b_k..c_k
    (0.7, 0.5),                            # half way down c_k..c_k + (b_k - a_k)
    (0.75, 0.0), (0.9, 0.0), (0.999, 0.0),
])
def test_single_contact_pulse_hand_values(tau, h):
    assert_allclose(single_contact_pulse(tau, A_K, B_K, C_K), h, atol=1e-12)


def test_single_contact_pulse_steps_when_a_equals_b():
    a = b = 0.3
    c = 0.6
    assert single_contact_pulse(0.2999, a, b, c) == 0.0
    assert single_contact_pulse(0.3, a, b, c) == 1.0
    assert single_contact_pulse(0.5999, a, b, c) == 1.0
    assert single_contact_pulse(0.6, a, b, c) == 0.0  # c + 0 ramp: straight back to 0
    assert single_contact_pulse(0.9, a, b, c) == 0.0


def test_single_contact_pulse_touching_the_end_of_the_period():
    # c_k + (b_k - a_k) = 1: the falling ramp ends exactly at tau = 1
    a, b, c = 0.2, 0.3, 0.9
    assert_allclose(single_contact_pulse(0.95, a, b, c), 0.5, atol=1e-12)
    assert single_contact_pulse(1.0 - 1e-12, a, b, c) < 1e-10


def test_single_contact_pulse_in_unit_range():
    for tau in np.linspace(0, 1, 1001, endpoint=False):
        h = single_contact_pulse(tau, A_K, B_K, C_K)
        assert 0.0 <= h <= 1.0


# ---------------------------------------------------------------------------
# load_sharing (MODEL.md 8)
# ---------------------------------------------------------------------------
def test_load_sharing_neighbours():
    f = _healthy()
    tau_m = 0.5 * (B_K + C_K)  # 0.5
    h, sigma, j, leaving = load_sharing(0.1, 5, Z1, A_K, B_K, C_K, f)
    assert (h, sigma, j, leaving) == (0.0, 0.5, 4, True)  # before tau_m: the pair leaving
    h, sigma, j, leaving = load_sharing(tau_m, 5, Z1, A_K, B_K, C_K, f)
    assert (h, sigma, j, leaving) == (1.0, 1.0, 6, False)  # from tau_m on: the pair entering
    h, sigma, j, leaving = load_sharing(0.3, 5, Z1, A_K, B_K, C_K, f)
    assert_allclose((h, sigma), (0.5, 0.75))
    assert (j, leaving) == (4, True)


def test_load_sharing_wraps_tooth_numbers():
    f = _healthy()
    assert load_sharing(0.1, 0, Z1, A_K, B_K, C_K, f)[2] == Z1 - 1
    assert load_sharing(0.9, Z1 - 1, Z1, A_K, B_K, C_K, f)[2] == 0


# ---------------------------------------------------------------------------
# mesh_stiffness Csz (MODEL.md 5, 8)
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("tau, expected", [(0.0, C), (0.3, C * (1 - 0.5 * G)),
                                           (0.5, C * (1 - G)), (0.9, C)])
def test_mesh_stiffness_healthy(tau, expected):
    for i in (0, 7, Z1 - 1):
        assert_allclose(mesh_stiffness(tau, i, Z1, C, G, A_K, B_K, C_K, _healthy()), expected,
                        rtol=1e-12)


def test_mesh_stiffness_cracked_tooth_hand_values():
    k, fk = 7, 0.25
    f = _healthy()
    f[k] = fk
    Csz = lambda tau, i: mesh_stiffness(tau, i, Z1, C, G, A_K, B_K, C_K, f)
    # own period, single contact: sigma = 1, only tooth k carries -> (1-g)*C*f_k
    assert_allclose(Csz(0.5, k), C * (1 - G) * fk, rtol=1e-12)
    # own period, double contact: half on k, half on the neighbour
    assert_allclose(Csz(0.1, k), C * (0.5 * fk + 0.5), rtol=1e-12)
    assert_allclose(Csz(0.9, k), C * (0.5 * fk + 0.5), rtol=1e-12)
    # own period on the ramp tau = 0.3: h = 0.5, sigma = 0.75
    assert_allclose(Csz(0.3, k), C * (1 - 0.5 * G) * (0.75 * fk + 0.25), rtol=1e-12)
    # the period before: k is the entering neighbour after tau_m
    assert_allclose(Csz(0.9, k - 1), C * (0.5 + 0.5 * fk), rtol=1e-12)
    assert_allclose(Csz(0.5, k - 1), C * (1 - G), rtol=1e-12)
    # the period after: k is the leaving neighbour before tau_m
    assert_allclose(Csz(0.1, k + 1), C * (0.5 + 0.5 * fk), rtol=1e-12)
    # two periods away: no effect
    assert_allclose(Csz(0.1, k + 2), C, rtol=1e-12)
    assert_allclose(Csz(0.9, k - 2), C, rtol=1e-12)


def test_mesh_stiffness_broken_tooth_zero_in_single_contact():
    f = _healthy()
    f[3] = 0.0
    assert mesh_stiffness(0.5, 3, Z1, C, G, A_K, B_K, C_K, f) == 0.0
    assert_allclose(mesh_stiffness(0.0, 3, Z1, C, G, A_K, B_K, C_K, f), 0.5 * C)


@pytest.mark.parametrize("factors", [
    {7: 0.25},
    {0: 0.075},                     # wraps round: period z1-1 -> period 0
    {Z1 - 1: 0.0},                  # broken, at the end of the numbering
    {3: 0.68, 4: 0.25, 10: 0.0},
])
def test_mesh_stiffness_continuous_across_mesh_periods(factors):
    f = _healthy()
    for k, v in factors.items():
        f[k] = v
    eps = 1e-12
    for i in range(Z1):
        end = mesh_stiffness(1.0 - eps, i, Z1, C, G, A_K, B_K, C_K, f)
        start = mesh_stiffness(0.0, (i + 1) % Z1, Z1, C, G, A_K, B_K, C_K, f)
        assert_allclose(end, start, rtol=1e-9, err_msg=f"period {i} -> {i + 1}")


def test_mesh_stiffness_continuous_at_middle_of_single_contact():
    # the neighbour switches at tau_m, where sigma = 1 and it carries nothing
    f = _healthy()
    f[6], f[8] = 0.1, 0.9
    tau_m = 0.5 * (B_K + C_K)
    before = mesh_stiffness(tau_m - 1e-12, 7, Z1, C, G, A_K, B_K, C_K, f)
    after = mesh_stiffness(tau_m, 7, Z1, C, G, A_K, B_K, C_K, f)
    assert_allclose(before, after, rtol=1e-9)


def test_mean_stiffness_against_numerical_mean():
    for (a, b, c, g) in [(A_K, B_K, C_K, G), (0.1, 0.3, 0.5, 0.614), (0.3, 0.3, 0.6, 0.2),
                         (0.2, 0.3, 0.9, 0.8)]:
        tau = (np.arange(200_000) + 0.5) / 200_000  # midpoint rule
        h = np.array([single_contact_pulse(t, a, b, c) for t in tau])
        assert_allclose(mean_stiffness(C, g, a, b, c), np.mean(C * (1 - g * h)), rtol=1e-6)
    # by hand for the defaults: pulse area c_k - a_k = 0.4, C*(1 - 0.4*0.4) = 1.68e9
    assert_allclose(mean_stiffness(C, G, A_K, B_K, C_K), 1.68e9, rtol=1e-12)


# ---------------------------------------------------------------------------
# error_shape, pitting, tooth errors (MODEL.md 6, 8; paper Eq. 1)
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("tau, a_e, expected", [
    (0.0, 0.5, 0.0), (0.25, 0.5, 0.5), (0.5, 0.5, 1.0), (0.75, 0.5, 0.5), (1.0, 0.5, 0.0),
    (0.05, 0.1, 0.5), (0.1, 0.1, 1.0), (0.55, 0.1, 0.5), (0.9, 0.1, 1 / 9),
])
def test_error_shape_triangle(tau, a_e, expected):
    assert_allclose(error_shape(tau, a_e), expected, atol=1e-12)


@pytest.mark.parametrize("tau, expected", [
    (0.1, 0.0), (0.2, 0.0), (0.21, 0.5), (0.22, 1.0), (0.4, 1.0), (0.58, 1.0), (0.59, 0.5),
    (0.6, 0.0), (0.7, 0.0),
])
def test_pitting_window_hand_values(tau, expected):
    assert_allclose(pitting_window(tau, 0.2, 0.6), expected, atol=1e-9)


def test_pitting_window_narrow_pit_peaks_at_half():
    # s1 - s0 = 0.02: the two ramps meet in the middle at 0.5
    assert_allclose(pitting_window(0.41, 0.4, 0.42), 0.5, atol=1e-9)
    assert pitting_window(0.405, 0.4, 0.42) < 0.5


def test_pitting_window_whole_period():
    assert pitting_window(0.0, 0.0, 1.0) == 0.0
    assert pitting_window(0.5, 0.0, 1.0) == 1.0


def test_pitting_depth_adds_pits_of_one_tooth():
    pits = np.array([[4, 5e-6, 0.2, 0.6],
                     [4, 2e-6, 0.5, 0.9],
                     [9, 7e-6, 0.0, 1.0]])
    assert_allclose(pitting_depth(0.3, 4, pits), 5e-6, rtol=1e-12)
    assert_allclose(pitting_depth(0.55, 4, pits), 7e-6, rtol=1e-12)  # both pits
    assert_allclose(pitting_depth(0.8, 4, pits), 2e-6, rtol=1e-12)
    assert pitting_depth(0.3, 5, pits) == 0.0                      # other tooth
    assert_allclose(pitting_depth(0.5, 9, pits), 7e-6, rtol=1e-12)
    assert pitting_depth(0.5, 4, NO_PITS) == 0.0


def test_tooth_error_is_triangle_minus_pit():
    e = np.full(Z1, 10e-6)
    e[2] = -4e-6
    pits = np.array([[2, 3e-6, 0.3, 0.7]])
    assert_allclose(tooth_error(0.25, 0, e, 0.5, pits), 5e-6, rtol=1e-12)
    assert_allclose(tooth_error(0.25, 2, e, 0.5, pits), -2e-6, rtol=1e-12)
    assert_allclose(tooth_error(0.5, 2, e, 0.5, pits), -4e-6 - 3e-6, rtol=1e-12)
    assert tooth_error(0.0, 5, e, 0.5, pits) == 0.0


def test_tooth_errors_eq1():
    z1, seed = 20, 12345
    l = np.random.default_rng(seed).random(z1)
    assert_allclose(tooth_errors(10.0, 0.0, seed, z1), np.full(z1, 10e-6), rtol=1e-15)
    assert_allclose(tooth_errors(10.0, 1.0, seed, z1), l * 10e-6, rtol=1e-15)
    assert_allclose(tooth_errors(10.0, 0.3, seed, z1), (1 - 0.3 * (1 - l)) * 10e-6, rtol=1e-15)
    assert_allclose(tooth_errors(-8.0, 0.5, seed, z1), (1 - 0.5 * (1 - l)) * -8e-6, rtol=1e-15)


def test_tooth_errors_seeded():
    a = tooth_errors(10.0, 0.5, 7, 20)
    assert a.shape == (20,)
    assert np.array_equal(a, tooth_errors(10.0, 0.5, 7, 20))
    assert not np.array_equal(a, tooth_errors(10.0, 0.5, 8, 20))
    # each e_i lies between (1 - r)*e1 and e1
    assert np.all((a >= 5e-6) & (a <= 10e-6))


# ---------------------------------------------------------------------------
# backlash_force (MODEL.md 4; paper Eq. 4)
# ---------------------------------------------------------------------------
L = 100e-6
CSZ = 1.5e9


@pytest.mark.parametrize("x, Er, expected", [
    (0.0, 0.0, 0.0),                  # in the middle of the clearance
    (99e-6, 0.0, 0.0),                # not yet touching
    (-99e-6, 0.0, 0.0),
    (L + 10e-6, 0.0, CSZ * 10e-6),    # drive side
    (-L - 10e-6, 0.0, -CSZ * 10e-6),  # back side, same stiffness
    (L - 5e-6, 5e-6, 0.0),            # the error shifts both flanks alike
    (L - 5e-6, 8e-6, CSZ * 3e-6),
    (-L + 5e-6, -8e-6, -CSZ * 3e-6),
    (L, -10e-6, 0.0),
])
def test_backlash_force_hand_values(x, Er, expected):
    assert_allclose(backlash_force(x, L, Er, CSZ), expected, rtol=1e-9, atol=1e-9)


def test_backlash_force_no_clearance_is_linear():
    for x in (-3e-6, 0.0, 2e-6):
        assert_allclose(backlash_force(x, 0.0, 1e-6, CSZ), CSZ * (x + 1e-6), rtol=1e-12)


def test_backlash_force_zero_stiffness():
    assert backlash_force(L + 1e-3, L, 0.0, 0.0) == 0.0


# ---------------------------------------------------------------------------
# Motor: Kloss (MODEL.md 9, 10)
# ---------------------------------------------------------------------------
N_SYNC, N_RATED, M_RATED, LAM = 1000.0, 980.0, 1950.0, 2.5
W0 = 2 * math.pi * N_SYNC / 60


def test_breakdown_slip_hand_value():
    # s_n = 0.02; s_b = 0.02*(2.5 + sqrt(5.25)) = 0.0958258...
    assert_allclose(breakdown_slip(N_SYNC, N_RATED, LAM), 0.02 * (2.5 + math.sqrt(5.25)),
                    rtol=1e-12)
    assert_allclose(breakdown_slip(N_SYNC, N_RATED, LAM), 0.0958258, rtol=1e-6)


def test_kloss_torque_hand_values():
    s_b = breakdown_slip(N_SYNC, N_RATED, LAM)
    M_b = LAM * M_RATED
    assert kloss_torque(W0, W0, s_b, M_b) == 0.0                       # no slip, no torque
    assert_allclose(kloss_torque(W0 * (1 - s_b), W0, s_b, M_b), M_b)   # breakdown
    # at rated slip s_n the formula gives M_rated exactly (s_b chosen that way)
    assert_allclose(kloss_torque(W0 * 0.98, W0, s_b, M_b), M_RATED, rtol=1e-12)
    # standstill s = 1
    assert_allclose(kloss_torque(0.0, W0, s_b, M_b), 2 * M_b * s_b / (1 + s_b ** 2))
    # above synchronous speed the machine brakes (generator)
    assert kloss_torque(W0 * 1.01, W0, s_b, M_b) < 0
    assert_allclose(kloss_torque(W0 * 1.01, W0, s_b, M_b), -kloss_torque(W0 * 0.99, W0, s_b, M_b))


def test_operating_speed_defaults_is_rated_speed():
    # With the defaults M_rN/u = load_factor*M_rated = M_rated.  The stable root of the Kloss
    # quadratic is s = s_b*(q - sqrt(q^2 - 1)), q = M_b/M = lambda; with
    # s_b = s_n*(lambda + sqrt(lambda^2 - 1)) the product is
    # s_n*(lambda^2 - (lambda^2 - 1)) = s_n, so w_op is exactly the rated speed, 980 rpm.
    w = operating_speed(M_RATED, N_SYNC, N_RATED, M_RATED, LAM)
    assert_allclose(w * 60 / (2 * math.pi), 980.0, rtol=1e-12)
    p = GearboxParams()
    w2 = operating_speed(p.load_factor * p.M_rated, p.n_sync_rpm, p.n_rated_rpm, p.M_rated,
                         p.breakdown_ratio)
    assert_allclose(w2, 2 * math.pi * 980.0 / 60, rtol=1e-12)


@pytest.mark.parametrize("load", [0.05, 0.5, 1.0, 1.7, 2.4])
def test_operating_speed_is_a_stable_root(load):
    M = load * M_RATED
    w = operating_speed(M, N_SYNC, N_RATED, M_RATED, LAM)
    s_b = breakdown_slip(N_SYNC, N_RATED, LAM)
    assert_allclose(kloss_torque(w, W0, s_b, LAM * M_RATED), M, rtol=1e-10)
    assert W0 * (1 - s_b) < w < W0  # between breakdown speed and synchronous speed


@pytest.mark.parametrize("M", [LAM * M_RATED, 3 * M_RATED, 0.0, -1.0])
def test_operating_speed_no_operating_point(M):
    with pytest.raises(ValueError, match="load_factor") as info:
        operating_speed(M, N_SYNC, N_RATED, M_RATED, LAM)
    assert "breakdown torque" in str(info.value)


# ---------------------------------------------------------------------------
# Friction (MODEL.md 7)
# ---------------------------------------------------------------------------
P = GearboxParams()
ALPHA = math.radians(P.pressure_angle_deg)
R1 = P.module_mm * 1e-3 * P.z1 / 2 * math.cos(ALPHA)
R2 = R1 * P.z2 / P.z1
P_B = 2 * math.pi * R1 / P.z1
TAN = math.tan(ALPHA)


def _friction(F, tau, i, f, w2, w3, mu=0.05, v_eps=0.01, pp=0.5, z1=Z1):
    h, sigma, j, leaving = load_sharing(tau, i, z1, A_K, B_K, C_K, f)
    return friction_moments(F, tau, i, j, leaving, sigma, f, w2, w3, R1, R2, TAN, P_B, pp,
                            mu, v_eps)


def test_friction_dissipates_over_random_states():
    rng = np.random.default_rng(2024)
    for _ in range(3000):
        f = np.where(rng.random(Z1) < 0.2, rng.choice([0.0, 0.075, 0.25, 0.68], Z1), 1.0)
        F = rng.normal(0, 3e4)
        tau = rng.random()
        i = int(rng.integers(Z1))
        w2 = rng.normal(100.0, 30.0)
        w3 = w2 / 3 + rng.normal(0, 1.0)
        mu = rng.uniform(0, 0.3)
        v_eps = 10 ** rng.uniform(-4, 0)
        pp = rng.uniform(0.0, 0.8)  # the range GearboxParams allows for the default gear (< 0.808)
        M1, M2 = _friction(F, tau, i, f, w2, w3, mu=mu, v_eps=v_eps, pp=pp)
        power = M1 * w2 - M2 * w3
        assert power <= 1e-9 * (abs(M1 * w2) + abs(M2 * w3) + 1.0), (F, tau, i, w2, w3)


def test_friction_zero_without_mu_or_load():
    f = _healthy()
    assert _friction(2e4, 0.3, 4, f, 100.0, 30.0, mu=0.0) == (0.0, 0.0)
    assert _friction(0.0, 0.3, 4, f, 100.0, 30.0) == (0.0, 0.0)


def test_friction_hand_value_single_contact():
    # tau = 0.5 (pitch point, single contact): pair i carries all of F, s_i = 0, so
    # rho1 = r1*tan(alpha), rho2 = r2*tan(alpha); pure rolling when w2*rho1 = w3*rho2.
    f = _healthy()
    w2 = 100.0
    w3 = w2 / 3  # r2/r1 = 3: no sliding at the pitch point
    assert_allclose(_friction(2e4, 0.5, 4, f, w2, w3), (0.0, 0.0), atol=1e-9)
    # with sliding far above v_eps, |T| = mu*F and the moments are T*rho
    w3 = w2 / 3 - 1.0
    M1, M2 = _friction(2e4, 0.5, 4, f, w2, w3)
    v_s = w2 * R1 * TAN - w3 * R2 * TAN
    T = -0.05 * 2e4 * math.tanh(v_s / 0.01)
    assert_allclose((M1, M2), (T * R1 * TAN, T * R2 * TAN), rtol=1e-12)


def test_friction_continuous_across_mesh_periods():
    f = _healthy()
    f[5] = 0.25
    for i in range(Z1):
        for w2, w3 in ((100.0, 33.0), (100.0, 34.0)):
            end = _friction(2e4, 1.0 - 1e-12, i, f, w2, w3)
            start = _friction(2e4, 0.0, (i + 1) % Z1, f, w2, w3)
            assert_allclose(end, start, rtol=1e-7, atol=1e-9)


# --- the equations shared by the kernel and the Python side -----------------------------

def test_shared_stiffness_hand_value():
    """Csz = C*(1 - g*h)*(sigma*f_i + (1 - sigma)*f_j), by hand."""
    from gearcore.model.mesh import shared_stiffness
    assert shared_stiffness(2e9, 0.3, 1.0, 0.75, 0.5, 1.0) == pytest.approx(2e9 * 0.7 * 0.625, rel=1e-15)
    assert shared_stiffness(2e9, 0.3, 0.0, 0.5, 1.0, 1.0) == pytest.approx(2e9, rel=1e-15)


def test_gear_geometry_hand_values():
    """Base radii m*z/2*cos(alpha), ratio z2/z1, base pitch 2*pi*r1/z1 (docs/model.md 3)."""
    from gearcore.model.geometry import gear_geometry
    r1, r2, u, p_b = gear_geometry(20, 40, 3.0, 20.0)
    assert r1 == pytest.approx(0.030 * 0.9396926207859084, rel=1e-14)
    assert r2 == pytest.approx(2 * r1, rel=1e-14)
    assert u == 2.0
    assert p_b == pytest.approx(math.pi * 3e-3 * 0.9396926207859084, rel=1e-14)


def test_mesh_period_and_frequency_are_inverse_and_match_hand_value():
    """980 rpm on 20 teeth: 326.67 mesh periods a second."""
    from gearcore.model.geometry import mesh_frequency, mesh_period
    w = 2 * math.pi * 980 / 60
    assert mesh_frequency(w, 20) == pytest.approx(980 * 20 / 60, rel=1e-14)
    assert mesh_period(w, 20) * mesh_frequency(w, 20) == pytest.approx(1.0, rel=1e-15)


def test_operating_slip_gives_the_torque_asked_for():
    """On the Kloss curve, the torque at the operating slip is the torque asked for."""
    from gearcore.model.motor import operating_slip
    s_b = breakdown_slip(1000.0, 980.0, 2.5)
    M_b = 2.5 * 1900.0
    for M in (100.0, 1900.0, 4000.0):
        s = operating_slip(M, M_b, s_b)
        assert 0 < s < s_b
        w0 = 2 * math.pi * 1000.0 / 60
        assert kloss_torque(w0 * (1 - s), w0, s_b, M_b) == pytest.approx(M, rel=1e-12)


def test_rated_speed_keeping_slip_keeps_the_rated_slip():
    from gearcore.model.motor import rated_speed_keeping_slip
    n = rated_speed_keeping_slip(1500.0, 1000.0, 980.0)
    assert n == pytest.approx(1470.0, rel=1e-15)
    assert 1 - n / 1500.0 == pytest.approx(1 - 980.0 / 1000.0, rel=1e-13)
