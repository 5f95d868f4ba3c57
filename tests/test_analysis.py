"""Known answers of the analyst's views: envelope, kurtogram, cepstrum, lifter, run-up, Campbell, limits."""

import io
import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import gearcore
from gearcore.diagnostics.cepstrum import lifter_spectrum, rahmonic_values, real_cepstrum
from gearcore.diagnostics.envelope import band_analytic, envelope_spectrum, fast_kurtogram, kurtogram_levels
from gearcore.diagnostics.runup import (campbell_crossings, order_map, speed_from_angle, speed_from_tach,
                                        speed_map, spectrogram)
from gearcore.diagnostics.spectra import sideband_cursors, strongest


# -- envelope ------------------------------------------------------------------

def test_envelope_spectrum_of_an_am_tone_peaks_at_its_modulation_frequency():
    fs, n = 20_000.0, 40_000
    t = np.arange(n) / fs
    fc, fm, m, A = 3000.0, 37.0, 0.4, 2.5
    x = A * (1 + m * np.cos(2 * np.pi * fm * t)) * np.cos(2 * np.pi * fc * t)
    x += 0.8 * np.sin(2 * np.pi * 700.0 * t)  # a tone outside the band is ignored
    f, amp, env = envelope_spectrum(x, fs, 2500.0, 3500.0)
    k = int(np.argmax(amp))
    assert f[k] == pytest.approx(fm, abs=fs / n)
    assert amp[k] == pytest.approx(m * A, rel=0.01)  # the envelope's line: m A
    assert_allclose(env[n // 10:-n // 10], A * (1 + m * np.cos(2 * np.pi * fm * t))[n // 10:-n // 10],
                    atol=1e-6 * A)


def test_band_analytic_of_a_cosine_is_the_complex_exponential():
    fs, n = 1000.0, 1000
    t = np.arange(n) / fs
    a = band_analytic(np.cos(2 * np.pi * 50 * t), fs, 40, 60)
    assert_allclose(a, np.exp(2j * np.pi * 50 * t), atol=1e-9)


def test_band_outside_the_record_names_the_parameter():
    with pytest.raises(ValueError, match="fs/2"):
        envelope_spectrum(np.ones(100), 100.0, 10.0, 80.0)


def test_kurtogram_chooses_the_band_of_repeated_impulses_in_noise():
    fs, n = 40_000.0, 80_000
    rng = np.random.default_rng(3)
    t = np.arange(n) / fs
    fr = 11_000.0  # resonance excited every 25 ms
    h = np.exp(-900 * t[:400]) * np.sin(2 * np.pi * fr * t[:400])
    imp = np.zeros(n)
    imp[::1000] = 1.0
    x = np.convolve(imp, h)[:n] * 3 + rng.normal(size=n)
    x += 5 * np.sin(2 * np.pi * 1500 * t)  # a strong tone: low kurtosis, not chosen
    kg = fast_kurtogram(x, fs, max_level=6)
    lo, hi = kg.band
    assert lo <= fr <= hi and hi - lo <= fs / 8
    assert kg.best > 2
    # Gaussian noise alone: every band's kurtosis near 0
    kn = fast_kurtogram(rng.normal(size=n), fs, max_level=4)
    assert np.nanmax(np.abs(kn.kurtosis)) < 0.3
    assert [b for _, b in kurtogram_levels(3)] == [1, 2, 3, 4, 6, 8]


# -- cepstrum ------------------------------------------------------------------

def impulse_train(fs, n, period, seed=1, noise=0.01):
    t = np.arange(n) / fs
    imp = np.zeros(n)
    imp[::int(round(period * fs))] = 1.0
    h = np.exp(-t[:400] * 600) * np.sin(2 * np.pi * 3000 * t[:400])
    return np.convolve(imp, h)[:n] + noise * np.random.default_rng(seed).normal(size=n)


def test_cepstrum_of_a_periodic_impulse_train_peaks_at_its_period():
    fs, n, P = 20_000.0, 40_000, 0.0125
    q, c = real_cepstrum(impulse_train(fs, n, P), fs)
    near = (q > 0.1 * P) & (q < 1.5 * P)
    assert q[near][np.argmax(c[near])] == pytest.approx(P, abs=1 / fs)
    off = (q > 0.1 * P) & (np.abs(((q / P) + 0.5) % 1 - 0.5) * P > 5 / fs)
    assert c[int(round(P * fs))] > 2.5 * np.percentile(np.abs(c[off]), 99)  # well above the floor
    # its rahmonics at 1, 2, 3 periods
    rah = rahmonic_values(q, c, 1 / P, count=3)
    assert_allclose([r[1] for r in rah], [P, 2 * P, 3 * P], atol=1 / fs)


def test_lifter_removes_one_shafts_family_and_keeps_a_tone_of_another():
    fs, n, P = 20_000.0, 40_000, 0.0125  # family spaced 80 Hz
    t = np.arange(n) / fs
    x = impulse_train(fs, n, P) + 0.05 * np.sin(2 * np.pi * 1234.5 * t)
    f, before, after = lifter_spectrum(x, fs, 1 / P)
    fam = np.round(np.arange(5, 60) * 80.0 * n / fs).astype(int)
    drop = 20 * np.log10(before[fam] / after[fam])
    assert np.median(drop) > 20  # the family is flattened into the floor
    k = int(round(1234.5 * n / fs))
    assert after[k] == pytest.approx(before[k], rel=0.5)  # the other tone stays within 6 dB


# -- run-up --------------------------------------------------------------------

def test_spectrogram_of_a_linear_chirp_follows_its_frequency():
    fs = 8000.0
    t = np.arange(int(8 * fs)) / fs
    f0, k = 100.0, 300.0
    x = 0.7 * np.sin(2 * np.pi * (f0 * t + k * t * t / 2))
    tt, f, S = spectrogram(x, fs, nperseg=1024, hop=256)
    df = f[1] - f[0]
    assert np.max(np.abs(f[np.argmax(S, axis=0)] - (f0 + k * tt))) <= df
    assert tt[0] >= 512 / fs - 1e-12 and tt[-1] <= t[-1] - 511 / fs + 1e-12  # frames inside
    # a steady sine on a bin reads its amplitude (single-sided, window gain corrected)
    _, f, S = spectrogram(0.7 * np.sin(2 * np.pi * 40 * df * t), fs, nperseg=1024, hop=256)
    assert_allclose(S[40], 0.7, rtol=1e-9)


def test_order_map_puts_an_order_line_on_its_order_during_a_run_up():
    fs = 10_000.0
    t = np.arange(int(6 * fs)) / fs
    speed = 2.0 + 3.0 * t  # rev/s, 2 -> 20
    angle = 2 * np.pi * (2.0 * t + 1.5 * t * t)
    x = np.sin(12 * angle) + 0.5 * np.sin(35 * angle)  # orders 12 and 35
    edges, orders, M = order_map(x, fs, speed, 50.0, 0.25, nperseg=1024)
    assert_allclose(speed_from_angle(t, angle)[10:-10], speed[10:-10], rtol=1e-6)
    fast = edges[:-1] > 8  # where the bin spacing is under 1.3 orders
    cols = np.flatnonzero(fast & np.isfinite(M).any(axis=0))
    peak = orders[np.nanargmax(M[:, cols], axis=0)]
    assert_allclose(peak, 12.0, atol=0.5)
    second = orders[np.nanargmax(np.where(orders[:, None] > 20, M[:, cols], np.nan), axis=0)]
    assert_allclose(second, 35.0, atol=0.5)
    e2, f2, F = speed_map(x, fs, speed, 1000.0, edges, nperseg=1024)
    col = cols[len(cols) // 2]
    s_mid = 0.5 * (edges[col] + edges[col + 1])
    assert f2[np.nanargmax(F[:, col])] == pytest.approx(12 * s_mid, abs=12 * (edges[1] - edges[0]) + 10)


def test_speed_from_tach_pulses():
    t = np.linspace(0, 4, 4001)
    pulses = np.sqrt(np.arange(1, 30) / 2.0)  # angle = 2 t^2 rev: speed 4 t
    s = speed_from_tach(t, pulses)
    mid = (t > 1) & (t < 3.5)
    assert_allclose(s[mid], 4 * t[mid], rtol=0.02)


def test_campbell_crossing_speed_is_f_n_over_k_z1():
    p = gearcore.GearboxParams()
    m = gearcore.modes(p)
    speed_op = m.w_op / (2 * math.pi)
    cross = campbell_crossings(m.frequencies_hz, p.z1, 10, speed_op)
    mesh = [c for c in cross if c["mode"] == m.mesh_mode]
    for c in mesh:  # k z1 f_s = f_n
        assert c["speed_hz"] == pytest.approx(m.f_n / (c["harmonic"] * p.z1), rel=1e-12)
        assert c["harmonic"] * p.z1 * c["speed_hz"] == pytest.approx(c["frequency_hz"])
    # the mesh mode is crossed by k = 8, 9, 10 below 16.33 rev/s (k = 7 would need 16.67)
    assert sorted(c["harmonic"] for c in mesh) == [8, 9, 10]
    assert all(c["speed_hz"] <= speed_op for c in cross)
    assert all(c["mode"] != 0 for c in cross)  # the rigid-body mode is no resonance


def test_campbell_cli_prints_the_crossings():
    from gearcore.cli import main

    out, err = io.StringIO(), io.StringIO()
    assert main(["campbell", "--orders", "9", "--json"], out=out, err=err) == 0
    doc = json.loads(out.getvalue())
    m = gearcore.modes()
    row = next(c for c in doc["crossings"] if c["mode"] == m.mesh_mode and c["harmonic"] == 9)
    assert row["speed_hz"] == pytest.approx(m.f_n / (9 * 20))
    assert row["speed_rpm"] == pytest.approx(60 * row["speed_hz"])
    assert max(c["harmonic"] for c in doc["crossings"]) == 9
    assert main(["campbell", "--orders", "0"], out=out, err=err) == 2
    assert "--orders" in err.getvalue()


def test_run_up_of_the_full_run_k_d_peaks_near_a_crossing_of_the_mesh_mode():
    from gearcore.diagnostics.analysis import runup_job

    o = runup_job(gearcore.GearboxParams().to_dict())
    assert o["samples"] > 140_000
    mesh = [c["speed_hz"] for c in o["crossings"] if c["mode"] == o["mesh_mode"]]
    edges = o["speed_edges"]
    kd = o["kd_speed"]
    top = int(np.nanargmax(kd))
    s_top = 0.5 * (edges[top] + edges[top + 1])
    # the run-up's largest K_d sits within 1 rev/s of a crossing of the mesh mode (k = 8: 14.58)
    assert min(abs(s_top - s) for s in mesh) < 1.0
    assert o["spectrogram"].dtype == np.float32 and o["spectrogram"].shape[0] == o["f"].size


# -- cursors and limits --------------------------------------------------------

def test_sideband_cursors_read_the_lines_at_k_z_plus_minus_m():
    orders = np.arange(0, 200, dtype=float)
    A = np.zeros(200)
    A[40], A[39], A[41], A[38], A[42] = 1.0, 0.3, 0.2, 0.1, 0.05
    rows = sideband_cursors(orders, A, 40, 1.0, 2)
    assert [r["amplitude"] for r in rows] == [0.1, 0.3, 1.0, 0.2, 0.05]
    # the wheel's family in a pinion average falls between the bins: not resolved
    assert not sideband_cursors(orders, A, 40, 1 / 3, 1)[0]["resolved"]
    assert strongest([0.1, np.nan, 3.0, 2.0], 2) == [2, 3]


def test_limits_flag_a_broken_tooth_and_pass_a_healthy_gear():
    from gearcore.diagnostics.indicators import diagnose, indicator_limits

    lim = indicator_limits()
    assert lim["fm4"]["warning"] < lim["fm4"]["alarm"] and "3" in lim["fm4"]["source"]
    assert lim["rms"]["warning"] is None  # a baseline limit needs a baseline
    healthy = diagnose(None, revolutions=10, baseline=True).status()
    assert all(s == "ok" for s in healthy.values()), healthy
    broken = diagnose(gearcore.preset("fig16"), revolutions=10, baseline=True).status()
    assert broken["fm4"] == "alarm" and broken["na4"] == "alarm" and broken["rms"] == "alarm"


def test_diagnose_cli_envelope_and_cepstrum():
    from gearcore.cli import main

    out, err = io.StringIO(), io.StringIO()
    code = main(["diagnose", "--preset", "fig16", "--revolutions", "6", "--baseline", "--envelope",
                 "--cepstrum", "--json"], out=out, err=err)
    assert code == 0, err.getvalue()
    doc = json.loads(out.getvalue())
    assert doc["status"]["fm4"] == "alarm" and doc["limits"]["fm4"]["basis"] == "rule"
    # a broken pinion tooth knocks once per pinion revolution: the envelope's top line is order 1
    top = doc["envelope"]["peaks"][0]
    assert top["order"] == pytest.approx(1.0, abs=0.05)
    assert doc["envelope"]["band_from"] == "kurtogram"
    pin = doc["cepstrum"]["rahmonics"]["pinion"]
    assert pin[0]["revolutions"] == pytest.approx(1.0, abs=0.01)
    out = io.StringIO()
    assert main(["diagnose", "--envelope", "--band", "2000:3000", "--revolutions", "2", "--json"],
                out=out, err=err) == 0
    assert json.loads(out.getvalue())["envelope"]["band_hz"] == [2000.0, 3000.0]
    assert main(["diagnose", "--envelope", "--band", "3000:99999"], out=out, err=err) == 2
    assert main(["diagnose", "--envelope", "--band", "x"], out=out, err=err) == 2
