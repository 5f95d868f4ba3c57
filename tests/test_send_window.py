"""The steady view sends the window shown (with a margin), not the whole record.

`gearcore.plotting.frames.frame(..., whole_record=True, margin=m)` sends every sample of the
window widened by m window widths on each side; the y ranges are still those of the
whole record.  The truths here are the record itself (numpy on the Result's arrays) and
the y-range rule written out (6 % of the span below, 32 % above for the scale bars).
"""

import numpy as np
import pytest

import gearcore
from gearcore.plotting.frames import PANELS, SEND_BLOCK, default_window, frame

from app.run import as_run

SEND_MARGIN = 0.5  # half a window on each side


@pytest.fixture(scope="module")
def runs():
    a = as_run(1, "steady", gearcore.simulate({"C_s": 120.0}, "steady", max_seconds=None)).as_mapping()
    b = as_run(2, "steady", gearcore.simulate({"C_s": 600.0}, "steady", max_seconds=None)).as_mapping()
    return a, b


def _expected_range(*ys):
    lo = min(float(np.min(y)) for y in ys)
    hi = max(float(np.max(y)) for y in ys)
    span = hi - lo
    return lo - 0.06 * span, hi + 0.32 * span


def test_window_and_margin_sent_at_full_resolution(runs):
    run, _ = runs
    w0, w1 = default_window(run, "ms", "3T")
    fr = frame(run, "ms", (w0, w1), whole_record=True, y_window=False, margin=SEND_MARGIN)
    x = run["signals"]["t"] * 1e3
    sent = fr["lines"]["x"]
    m = SEND_MARGIN * (w1 - w0)
    inside = x[(x >= w0 - m) & (x <= w1 + m)]
    # every sample of the widened window, in order, out to whole blocks of samples
    assert np.all(np.isin(inside, sent))
    assert len(sent) <= len(inside) + 2 + 2 * (SEND_BLOCK - 1)
    i0 = int(np.searchsorted(x, sent[0]))
    assert i0 % SEND_BLOCK == 0 and (i0 + len(sent)) % SEND_BLOCK in (0, len(x) % SEND_BLOCK)

    assert np.all(np.diff(sent) > 0)
    # a tenth of the record or so for the 3 T window, not all of it
    assert len(sent) < len(x) / 5
    k0 = int(np.searchsorted(x, sent[0]))
    for name, *_ in PANELS:
        np.testing.assert_array_equal(fr["lines"][name],
                                      np.asarray(run["signals"][name][k0:k0 + len(sent)], dtype=np.float32))
    assert fr["stats"]["full_resolution"]


def test_windows_a_hair_apart_send_the_same_samples(runs):
    """A link writes its window with six digits: the page opened there sends what the
    page that wrote it sends."""
    run, _ = runs
    x = run["signals"]["t"] * 1e3
    rng = np.random.default_rng(11)
    for _ in range(50):
        a = rng.uniform(x[0], x[-1] - 10.0)
        w = (a, a + rng.uniform(1.0, 9.0))
        written = tuple(float(f"{v:.6g}") for v in w)
        f1 = frame(run, "ms", w, whole_record=True, y_window=False, margin=SEND_MARGIN)
        f2 = frame(run, "ms", written, whole_record=True, y_window=False, margin=SEND_MARGIN)
        np.testing.assert_array_equal(f1["lines"]["x"], f2["lines"]["x"])


def test_y_ranges_are_the_whole_records(runs):
    run, ref = runs
    w = default_window(run, "ms", "3T")
    fr = frame(run, "ms", w, whole_record=True, y_window=False, margin=SEND_MARGIN)
    for name in ("Kd", "Da", "Dv", "Kd1"):
        assert fr["y_ranges"][name] == pytest.approx(_expected_range(run["signals"][name]), rel=1e-12)
    # with a pinned reference: both whole records
    fr = frame(run, "ms", w, ref, whole_record=True, y_window=False, margin=SEND_MARGIN)
    for name in ("Kd", "Da", "Dv"):
        assert fr["y_ranges"][name] == pytest.approx(
            _expected_range(run["signals"][name], ref["signals"][name]), rel=1e-12)
    assert len(fr["refs"]["x"]) < len(ref["signals"]["t"]) / 5


def test_peaks_in_view_kept(runs):
    run, _ = runs
    w0, w1 = default_window(run, "ms", "3T")
    fr = frame(run, "ms", (w0, w1), whole_record=True, y_window=False, margin=SEND_MARGIN)
    x = run["signals"]["t"] * 1e3
    view = (x >= w0) & (x <= w1)
    sx = fr["lines"]["x"]
    sview = (sx >= w0) & (sx <= w1)
    for name in ("Kd", "Da"):
        y = np.asarray(run["signals"][name], dtype=np.float32)
        assert fr["lines"][name][sview].max() == y[view].max()
        assert fr["lines"][name][sview].min() == y[view].min()


def test_whole_window_sends_whole_record(runs):
    run, _ = runs
    fr = frame(run, "ms", default_window(run, "ms", "all"), whole_record=True, y_window=False,
               margin=SEND_MARGIN)
    assert len(fr["lines"]["x"]) == len(run["signals"]["t"])
