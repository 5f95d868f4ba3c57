"""ISO 6336-1 method B: the piecewise K_v curve, its coefficients, and the resonance speed
against the model's own two-mass mesh mode."""

import math

import numpy as np
from numpy.testing import assert_allclose

import gearcore
from gearcore.studies.iso6336 import (cv_coefficients, dynamic_factor, inputs_from_params, kv_method_b,
                                      resonance_speed_rpm)


def test_kv_regions_by_hand():
    # B_p = B_f = 0, B_k = 1, eps_gamma = 1.6: K = C_v3 = 0.23; main = 1 + C_v4 = 1.9;
    # super = C_v7 = 0.125 sin(pi (1.6 - 2)) + 0.875
    sup = 0.125 * math.sin(math.pi * (1.6 - 2.0)) + 0.875
    assert_allclose(kv_method_b(0.5, 0, 0, 1, 1.6), 1 + 0.5 * 0.23)
    assert_allclose(kv_method_b(1.0, 0, 0, 1, 1.6), 1.9)
    assert_allclose(kv_method_b(2.0, 0, 0, 1, 1.6), sup)
    assert_allclose(kv_method_b(1.3, 0, 0, 1, 1.6), sup + (1.9 - sup) / 0.35 * 0.2)
    # the intermediate range joins the two ends
    assert_allclose(kv_method_b(1.5 - 1e-12, 0, 0, 1, 1.6), sup, atol=1e-9)
    assert_allclose(kv_method_b(1.15 + 1e-12, 0, 0, 1, 1.6), 1.9, atol=1e-9)


def test_cv_coefficients_continuous_where_the_table_changes_form():
    lo, hi = cv_coefficients(2.0), cv_coefficients(2.0 + 1e-9)
    assert_allclose(lo[6], hi[6], atol=1e-6)  # C_v7 is continuous at 2
    assert_allclose(cv_coefficients(1.5)[6], cv_coefficients(1.5 + 1e-9)[6], atol=1e-6)
    assert_allclose(cv_coefficients(2.5)[6], cv_coefficients(2.5 + 1e-9)[6], atol=1e-6)


def test_resonance_speed_is_the_two_mass_mesh_mode():
    # with the shafts made soft the model's mesh mode is the pinion-wheel pair alone
    p = gearcore.GearboxParams(k1=1e2, k2=1e2, g=0.0)
    inp = inputs_from_params(p)
    f_iso = resonance_speed_rpm(inp) * p.z1 / 60  # mesh frequency at resonance [Hz]
    # ISO's c_gamma = c'(0.75 eps + 0.25); with g = 0 the model's C_m = C = c'
    assert_allclose(f_iso * math.sqrt(1.0 / (0.75 * inp.eps_gamma + 0.25)), gearcore.modes(p).f_n,
                    rtol=1e-3)


def test_dynamic_factor_of_default_gear():
    p = gearcore.GearboxParams()
    inp = inputs_from_params(p)
    assert inp.f_pb_um == 0.0 and inp.f_f_um == 10.0 and inp.eps_gamma == 2 - (0.65 - 0.25)
    d = dynamic_factor(np.array([980.0, 7000.0]), inp)
    assert d["N_S"] == 0.85  # 24.4 kN over 80 mm is above 100 N/mm
    assert_allclose(d["B_f"], (0.6 * 2e9) * 10e-6 / inp.F_t)
    assert d["K_v"][0] < d["K_v"][1]
