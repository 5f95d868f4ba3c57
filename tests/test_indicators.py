"""Condition indicators: known answers and the trend the paper's cracked tooth must show.

Known answers come from probability and trigonometry, not from this code:
the 4th, 6th and 8th standardised moments of a normal law are 3, 15 and 105;
a sine has kurtosis 1.5, crest factor sqrt(2), and FM0 = 2 when it is the
only mesh harmonic; an amplitude-modulated mesh tone has sidebands m/2.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import gearcore
from gearcore.diagnostics.indicators import (INDICATORS, condition_indicators, crest_factor, diagnose,
                                             energy_ratio, fm0, fm4, kurtosis, m6a, m8a, na4, nb4, rms,
                                             sideband_level)
from gearcore.diagnostics.tsa import difference_signal, residual_signal

M = 2 ** 20


@pytest.fixture(scope="module")
def gauss():
    return np.random.default_rng(12).standard_normal(M)


def test_gaussian_noise_moments(gauss):
    d = difference_signal(gauss, 20)  # a few orders removed: still Gaussian
    assert_allclose(fm4(d), 3.0, rtol=0.02)
    assert_allclose(m6a(d), 15.0, rtol=0.04)
    assert_allclose(m8a(d), 105.0, rtol=0.08)
    assert_allclose(kurtosis(gauss), 3.0, rtol=0.02)
    assert_allclose(na4(residual_signal(gauss, 20)), 3.0, rtol=0.02)


def test_sine_known_answers():
    theta = 2 * math.pi * np.arange(4096) / 4096
    x = 2.0 * np.sin(20 * theta)
    assert_allclose(rms(x), 2.0 / math.sqrt(2), rtol=1e-12)
    assert_allclose(crest_factor(x), math.sqrt(2), rtol=1e-6)
    assert_allclose(kurtosis(x), 1.5, rtol=1e-9)
    assert_allclose(fm0(x, 20), 2.0, rtol=1e-6)


def test_sideband_level_and_energy_ratio_of_modulated_tone():
    theta = 2 * math.pi * np.arange(4096) / 4096
    m = 0.4
    x = (1 + m * np.cos(theta)) * np.cos(20 * theta)
    # sidebands m/2 each at orders 19 and 21; std of x from its three lines
    std = math.sqrt(0.5 + 2 * (m / 2) ** 2 / 2)
    assert_allclose(sideband_level(x, 20), m / std, rtol=1e-9)
    # energy ratio: add a non-regular line of known amplitude
    y = x + 0.3 * np.cos(7 * theta)
    d = difference_signal(y, 20)
    assert_allclose(energy_ratio(y, d), (0.3 / math.sqrt(2)) / math.sqrt(0.5 + m ** 2 / 4),
                    rtol=1e-9)


def test_na4_and_nb4_use_the_run_ensemble(gauss):
    r = gauss[:8192]
    h = 2.0 * gauss[8192:16384]
    c = r - r.mean()
    expected = np.mean(c ** 4) / ((np.var(r) + np.var(h)) / 2) ** 2
    assert_allclose(na4(r, [h]), expected, rtol=1e-12)
    assert na4(r, [h]) < na4(r)  # a louder history lowers the statistic
    assert np.isfinite(nb4(r, 20, [h]))


@pytest.fixture(scope="module")
def cracked_vs_healthy():
    crack = [{"kind": "stiffness", "tooth": 5, "factor": 0.075}]
    d = diagnose(gearcore.GearboxParams(faults=crack), revolutions=8, snr_db=20.0, baseline=True)
    return d.indicators, d.baseline


@pytest.mark.parametrize("name", ["fm4", "na4"])
def test_indicator_rises_for_cracked_tooth(cracked_vs_healthy, name):
    cracked, healthy = cracked_vs_healthy
    assert healthy[name] < 4.0  # a healthy gear's difference/residual signal is nearly Gaussian
    assert cracked[name] > 3 * healthy[name]


def test_cracked_tooth_trend_with_severity():
    values = []
    for factor in (1.0, 0.25, 0.075):
        faults = [] if factor == 1.0 else [{"kind": "stiffness", "tooth": 5, "factor": factor}]
        d = diagnose(gearcore.GearboxParams(faults=faults), revolutions=6, snr_db=20.0)
        values.append(d.indicators["fm4"])
    assert values[0] < values[1] < values[2]


def test_condition_indicators_returns_every_indicator():
    x = np.random.default_rng(1).standard_normal(2560)
    ind = condition_indicators(x, 20)
    assert list(ind) == list(INDICATORS)
    assert all(np.isfinite(v) for v in ind.values())
