"""The measured-like housing signal: transfer path, tones, noise level, tachometer, seeds.

Truths are independent of the code under test: the frequency response of the
continuous resonance w^2/(s^2 + 2 zeta w s + w^2), the definition of SNR, and
the mesh position the solver reports for each sample.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import gearcore
from gearcore.diagnostics.signals import (Housing, housing_response, measure, pulse_times, shaft_angle,
                                          tachometer)

FS = 40_000.0


@pytest.fixture(scope="module")
def steady():
    return gearcore.simulate(show_mesh=100)


def _steady_sine_gain(f, f_h=4000.0, zeta=0.05):
    t = np.arange(int(0.2 * FS)) / FS
    y = housing_response(np.sin(2 * math.pi * f * t), FS, f_h, zeta)
    tail = slice(len(t) // 2, None)
    # least-squares amplitude and phase of the steady response
    A = np.column_stack([np.sin(2 * math.pi * f * t[tail]), np.cos(2 * math.pi * f * t[tail])])
    (a, b), *_ = np.linalg.lstsq(A, y[tail], rcond=None)
    return math.hypot(a, b), math.degrees(math.atan2(b, a))


def test_housing_response_gain_matches_continuous_resonance():
    f_h, zeta = 4000.0, 0.05
    for f in (200.0, 1000.0, 4000.0, 6000.0, 12000.0):
        gain, phase = _steady_sine_gain(f, f_h, zeta)
        # a bilinear transform pre-warped at f_h maps digital f to analog
        # f_h*tan(pi f/fs)/tan(pi f_h/fs), where the continuous response holds
        r = math.tan(math.pi * f / FS) / math.tan(math.pi * f_h / FS)
        exact = 1.0 / math.hypot(1 - r * r, 2 * zeta * r)
        assert_allclose(gain, exact, rtol=2e-3)
    assert_allclose(_steady_sine_gain(f_h, f_h, zeta)[0], 1 / (2 * zeta), rtol=1e-3)
    assert_allclose(_steady_sine_gain(50.0, f_h, zeta)[0], 1.0, rtol=1e-3)
    _, phase = _steady_sine_gain(f_h, f_h, zeta)
    assert_allclose(phase, -90.0, atol=0.5)


def test_housing_response_rejects_resonance_above_nyquist():
    with pytest.raises(ValueError, match="f_h"):
        housing_response(np.zeros(100), 1000.0, f_h=600.0)
    with pytest.raises(ValueError, match="zeta"):
        Housing(zeta=1.5)


def test_shaft_angle_reproduces_the_reported_mesh_position(steady):
    phi2 = shaft_angle(steady, "pinion")
    z1 = steady.params.z1
    pom = phi2 * z1 / (2 * math.pi)
    assert np.all(np.diff(phi2) > 0)
    assert_allclose(np.floor(pom) % z1, steady.tooth, atol=0)
    assert_allclose(pom - np.floor(pom), steady.tau, atol=1e-9)
    # whole revolutions before the record: the mean speed times the start time
    assert abs(phi2[0] - steady.meta["w_op"] * steady.t[0]) < math.pi / z1
    assert_allclose(shaft_angle(steady, "wheel"), phi2 / steady.meta["u"])


def test_tachometer_pulses_fall_on_whole_revolutions(steady):
    phi2 = shaft_angle(steady)
    v = tachometer(steady.t, phi2)
    pulses = pulse_times(steady.t, v)
    revs = np.arange(math.ceil(phi2[0] / (2 * math.pi)), math.floor(phi2[-1] / (2 * math.pi)) + 1)
    truth = np.interp(2 * math.pi * revs, phi2, steady.t)
    assert pulses.size == truth.size
    # within a thousandth of a sample period
    assert np.max(np.abs(pulses - truth)) < 1e-3 * (steady.t[1] - steady.t[0])


def test_noise_level_matches_snr(steady):
    for snr in (0.0, 10.0, 30.0):
        m = measure(steady, snr_db=snr, seed=1)
        ratio = np.mean(m.parts["sync"] ** 2) / np.mean(m.parts["noise"] ** 2)
        assert_allclose(10 * np.log10(ratio), snr, atol=0.1)


def test_tones_sit_at_their_orders(steady):
    m = measure(steady, tones=((1.37, 0.5),), random_level=0.0, snr_db=None, seed=2)
    o = m.parts["tones"]
    assert_allclose(np.sqrt(np.mean(o ** 2)), 0.5 * np.sqrt(np.mean(m.clean ** 2)) / math.sqrt(2),
                    rtol=0.02)
    f = np.fft.rfftfreq(o.size, 1 / m.fs)
    peak = f[np.argmax(np.abs(np.fft.rfft(o * np.hanning(o.size))))]
    assert abs(peak - 1.37 * m.shaft_hz["pinion"]) <= f[1]


def test_measure_is_reproducible_and_seeded(steady):
    a = measure(steady, seed=5)
    b = measure(steady, seed=5)
    c = measure(steady, seed=6)
    assert np.array_equal(a.x, b.x)
    assert not np.allclose(a.x, c.x)
    # changing one level leaves the other draws alone
    d = measure(steady, seed=5, snr_db=0.0)
    assert np.array_equal(a.parts["random"], d.parts["random"])
    assert np.array_equal(a.parts["tones"], d.parts["tones"])


def test_measure_rejects_non_uniform_time_grid():
    r = gearcore.simulate(scenario="full", t_runup=0.05, t_free=0.02, t_ramp=0.02, t_const=0.02,
                          samples_per_mesh=16)
    r2 = gearcore.Result({**r.signals, "t": r.t ** 1.01}, r.meta, r.params)
    with pytest.raises(ValueError, match="uniform"):
        measure(r2)
    with pytest.raises(ValueError, match="snr_db"):
        measure(r, snr_db=float("nan"))
