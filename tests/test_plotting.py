"""The data the five panels show (gearcore.plotting.frames.frame), without a browser."""

import math

import numpy as np
import pytest
from scipy import stats

import gearcore
from gearcore.diagnostics.correlation import pearson
from gearcore.plotting.frames import FULL_RESOLUTION_LIMIT, PANELS, frame


@pytest.fixture(scope="module")
def full_run():
    r = gearcore.simulate(gearcore.GearboxParams(), "full")
    return {"signals": r.signals, "meta": r.meta}


def test_pearson_matches_scipy_on_the_common_finite_samples():
    rng = np.random.default_rng(3)
    a = rng.normal(size=5000)
    b = 0.3 * a + rng.normal(size=5000) + 1e6  # far from zero: no cancellation allowed
    a[[5, 17, 400]] = np.nan
    b[[17, 999]] = np.inf
    ok = np.isfinite(a) & np.isfinite(b)
    want = stats.pearsonr(a[ok], b[ok]).statistic
    assert pearson(a, b) == pytest.approx(want, rel=1e-10)
    assert pearson(a, -b) == pytest.approx(-want, rel=1e-10)


@pytest.mark.parametrize("a, b", [([1.0, 2.0], [3.0, 4.0]),            # fewer than 3 samples
                                  ([1.0, 1.0, 1.0], [1.0, 2.0, 3.0]),  # no variance
                                  ([np.nan] * 4, [1.0, 2.0, 3.0, 4.0])])
def test_pearson_undefined_is_nan(a, b):
    assert math.isnan(pearson(a, b))


def test_reduced_full_run_keeps_every_signals_peaks_and_periods(full_run):
    fr = frame(full_run, "ms")
    sig = full_run["signals"]
    assert not fr["stats"]["full_resolution"]
    lines = fr["lines"]
    n = len(lines["x"])
    assert 2_000 < n <= 5 * 2_000 and np.all(np.diff(lines["x"]) > 0)
    for name, *_ in PANELS:
        y = sig[name][np.isfinite(sig[name])]
        shown = lines[name][np.isfinite(lines[name])]
        # peak-preserving: the extremes of the whole run are among the points drawn
        assert shown.max() == pytest.approx(y.max(), rel=1e-6)
        assert shown.min() == pytest.approx(y.min(), rel=1e-6)
    # the readout is over every sample of the window, not the reduced points
    ok = np.isfinite(sig["Kd"]) & np.isfinite(sig["Da"])
    assert fr["stats"]["r_Kd_Da"] == pytest.approx(stats.pearsonr(sig["Kd"][ok], sig["Da"][ok]).statistic,
                                                   rel=1e-9)
    # the period boundaries (dashed lines) where the period column changes
    t = sig["t"]
    i = np.flatnonzero(np.diff(sig["period"])) + 1
    np.testing.assert_allclose(fr["periods"]["x"], t[i] * 1e3)
    assert len(fr["periods"]["x"]) == 3 and fr["overview_labels"]["text"] == [
        "1 run-up", "2 free rotation", "3 rising load", "4 constant load"]


def test_zoomed_window_is_full_resolution(full_run):
    sig = full_run["signals"]
    fr = frame(full_run, "ms", window=(3000.0, 3020.0))
    assert fr["stats"]["full_resolution"]
    x = fr["lines"]["x"]
    inside = (sig["t"] * 1e3 >= 3000.0) & (sig["t"] * 1e3 <= 3020.0)
    assert len(x) <= FULL_RESOLUTION_LIMIT
    # every sample in the window, plus at most one either side so the lines reach the edges
    assert inside.sum() <= len(x) <= inside.sum() + 2
    np.testing.assert_allclose(np.diff(x), np.diff(sig["t"][:2])[0] * 1e3, rtol=1e-9)
