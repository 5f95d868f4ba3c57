"""Synchronous summation: against the simulated signal itself and against known signals.

- The average of the clean signal is the simulated signal per revolution: the
  solver's samples of every revolution, placed at their true shaft angle (from
  the mesh position the solver reports), agree with the average.
- Non-synchronous random content falls as 1/sqrt(N).
- Regular, residual and difference signals remove exactly the orders they name.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.interpolate import CubicSpline, PchipInterpolator

import gearcore
from gearcore.diagnostics.signals import measure, shaft_angle
from gearcore.diagnostics.spectra import order_lines, order_spectrum
from gearcore.diagnostics.tsa import (average, cubic_spline, difference_signal, pchip, regular_signal,
                                      residual_signal, synchronous_average)


def _at_angles(avg, theta):
    """The average (one periodic revolution) evaluated at angles theta."""
    g = np.append(avg.angle, 2 * math.pi)
    return CubicSpline(g, np.append(avg.x, avg.x[0]), bc_type="periodic")(np.mod(theta, 2 * math.pi))


@pytest.mark.parametrize("shaft", ["pinion", "wheel"])
def test_tsa_of_clean_signal_equals_simulated_signal_per_revolution(shaft):
    # random tooth errors and a mildly cracked tooth: a pattern that repeats once per revolution
    p = gearcore.GearboxParams(r=0.5, seed=3, faults=[{"kind": "stiffness", "tooth": 4, "factor": 0.68}])
    z = p.z1 if shaft == "pinion" else p.z2
    r = gearcore.simulate(p, show_mesh=5 * z + p.z1 + 1)
    m = measure(r, housing=None, tones=(), random_level=0.0, snr_db=None)
    avg = average(m, shaft, samples_per_rev=z * p.samples_per_mesh)
    assert avg.revolutions >= 4
    ang = shaft_angle(r, shaft)
    k_end = math.floor(ang[-1] / (2 * math.pi))
    sel = (ang >= (k_end - avg.revolutions) * 2 * math.pi) & (ang < k_end * 2 * math.pi)
    err = _at_angles(avg, ang[sel]) - r.Da[sel]
    rms = np.sqrt(np.mean(r.Da[sel] ** 2))
    # the solver's own revolution-to-revolution spread and the speed ripple within a
    # revolution (a once-per-revolution tachometer cannot follow it) are below 2 %
    assert np.sqrt(np.mean(err ** 2)) < 0.02 * rms
    # the per-revolution pattern is really there: the average is not one mesh period repeated
    per_mesh = avg.x.reshape(z, -1)
    assert np.ptp(per_mesh.max(axis=1)) > 0.05 * np.ptp(avg.x)


def test_non_synchronous_content_falls_as_one_over_sqrt_n():
    r = gearcore.simulate(show_mesh=66 * 20 + 21)
    Ns = [1, 4, 16, 64]
    levels = {n: [] for n in Ns}
    for seed in range(4):
        m = measure(r, snr_db=0.0, random_level=1.0, seed=seed)
        for n in Ns:
            for part in ("noise", "random"):
                a = average(m, "pinion", n, signal=part)
                levels[n].append(np.sqrt(np.mean(a.x ** 2)) / np.sqrt(np.mean(m.parts[part] ** 2)))
    mean = np.array([np.mean(levels[n]) for n in Ns])
    slope = np.polyfit(np.log(Ns), np.log(mean), 1)[0]
    assert_allclose(slope, -0.5, atol=0.04)
    assert_allclose(mean * np.sqrt(Ns), mean[0], rtol=0.1)


def test_synchronous_average_of_known_signal_with_varying_speed():
    # a shaft speeding up 20 % over the record; signal = orders 5 and 20 of the shaft angle
    fs, T = 20_000.0, 2.0
    t = np.arange(int(fs * T)) / fs
    f0, f1 = 20.0, 24.0
    angle = 2 * math.pi * (f0 * t + 0.5 * (f1 - f0) / T * t ** 2)
    x = np.cos(5 * angle) + 0.5 * np.sin(20 * angle)
    revs = np.arange(1, math.floor(angle[-1] / (2 * math.pi)) + 1)
    pulses = np.interp(2 * math.pi * revs, angle, t)
    theta, mean, per_rev = synchronous_average(t, x, pulses, samples_per_rev=512)
    truth = np.cos(5 * theta) + 0.5 * np.sin(20 * theta)
    assert_allclose(mean, truth, atol=2e-3)
    assert per_rev.shape == (revs.size - 1, 512)


def test_derived_signals_remove_exactly_their_orders():
    M, z = 1024, 20
    theta = 2 * math.pi * np.arange(M) / M
    parts = {o: np.cos(o * theta + 0.1 * o) for o in (0, 1, 2, 3, 7, 19, 20, 21, 22, 40, 41, 55)}
    x = sum(parts.values())
    reg = regular_signal(x, z, shaft_harmonics=3)
    res = residual_signal(x, z, shaft_harmonics=3)
    dif = difference_signal(x, z, shaft_harmonics=3)
    assert_allclose(reg, sum(parts[o] for o in (0, 1, 2, 3, 20, 40)), atol=1e-10)
    assert_allclose(res, sum(parts[o] for o in (7, 19, 21, 22, 41, 55)), atol=1e-10)
    assert_allclose(dif, parts[7] + parts[22] + parts[55], atol=1e-10)


def test_order_spectrum_reads_amplitudes_and_labels_lines():
    M = 2048
    theta = 2 * math.pi * np.arange(M) / M
    x = 3.0 * np.cos(20 * theta) + 0.25 * np.cos(19 * theta) + 0.5 * np.sin(40 * theta)
    orders, A = order_spectrum(x)
    assert_allclose(A[[19, 20, 40]], [0.25, 3.0, 0.5], atol=1e-12)
    labels = {line.label: line.at for line in order_lines(20, 45, sidebands=1)}
    assert labels["1xGMF"] == 20 and labels["1xGMF-1xP"] == 19 and labels["2xGMF+1xP"] == 41


def test_average_refuses_more_revolutions_than_recorded():
    r = gearcore.simulate()
    m = measure(r)
    with pytest.raises(ValueError, match="revolutions"):
        average(m, "pinion", 50)


@pytest.mark.parametrize("n", [4, 5, 37, 2000])
def test_interpolants_are_scipys(n):
    # the resampling's own spline and PCHIP give scipy's CubicSpline and PchipInterpolator
    rng = np.random.default_rng(n)
    x = np.cumsum(rng.uniform(0.5, 1.5, n)) * 1e-4 + 2.0
    y = rng.standard_normal(n)
    xi = np.concatenate([[x[0], x[-1], x[n // 2]], np.sort(rng.uniform(x[0], x[-1], 500))])
    assert_allclose(cubic_spline(x, y, xi), CubicSpline(x, y)(xi), rtol=1e-13, atol=1e-13)
    c = np.arange(min(n, 12), dtype=float)
    tp = np.cumsum(rng.uniform(0.05, 0.07, c.size))
    for yy in (tp, rng.standard_normal(c.size)):  # monotone, and with sign changes
        ci = np.concatenate([c, rng.uniform(c[0], c[-1], 300)])
        assert_allclose(pchip(c, yy, ci), PchipInterpolator(c, yy)(ci), rtol=1e-13, atol=1e-13)
