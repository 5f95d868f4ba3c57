"""The Diagnostics tab's analyst views without a browser: they draw what gearcore computes, and
bad settings give a message, not an exception."""

import math

import numpy as np
import pytest

pn = pytest.importorskip("panel")

import gearcore  # noqa: E402
from app.analysis_view import RunupView, SpectrumView  # noqa: E402
from app.diagnostics_view import DiagnosticsView  # noqa: E402
from gearcore.diagnostics.envelope import envelope_spectrum  # noqa: E402
from gearcore.diagnostics.spectra import order_spectrum  # noqa: E402


@pytest.fixture(scope="module")
def view():
    return DiagnosticsView(gearcore.preset("fig16"), revolutions=4)


def test_spectrum_view_draws_the_average_and_its_cursor_family(view):
    s = view.spectrum_view
    s.param.update(source="synchronous average", axis="order", scale="linear", harmonic=3, sidebands=2,
                   family="pinion")
    o, a = order_spectrum(view.diagnosis.average.x)
    assert list(s.src.data["y"]) == list(a)
    assert s.src_tab.data["at"] == pytest.approx([58.0, 59.0, 60.0, 61.0, 62.0], abs=1e-9)
    assert s.src_tab.data["amplitude"] == [a[58], a[59], a[60], a[61], a[62]]
    assert s.fig.x_range.end == pytest.approx(1.3 * view.diagnosis.result.meta["f_n"]
                                              / view.diagnosis.average.shaft_hz)
    # a harmonic beyond the band: the cursors read nothing, nothing raises
    s.harmonic = 200
    assert all(math.isnan(v) for v in s.src_tab.data["amplitude"])


def test_envelope_view_takes_a_typed_band_and_says_why_a_bad_one_is_refused(view):
    e = view.envelope_view
    m = view.diagnosis.measurement
    e.param.update(band="typed in", f_lo=1800.0, f_hi=2800.0)
    f, A, _ = envelope_spectrum(m.x, m.fs, 1800.0, 2800.0)
    n = len(e.src_env.data["f"])
    assert np.array_equal(e.src_env.data["amp"], A[:n])
    shown = dict(e.src_env.data)
    e.f_hi = 1e6  # past Nyquist
    assert e._env_note.object.startswith("**No envelope:**") and "fs/2" in e._env_note.object
    assert e.src_env.data["amp"] is shown["amp"]  # the last good envelope stays
    e.param.update(band="fast kurtogram")


def test_wheel_average_and_run_up_without_a_browser():
    v = DiagnosticsView(gearcore.GearboxParams(), revolutions=2, shaft="wheel")
    s = v.spectrum_view
    assert s._sig["teeth"] == 60 and s.src_tab.data["at"][3] == pytest.approx(60.0, abs=1e-9)  # k z2 on the wheel's orders
    v.refresh_runup()
    assert v.runup["samples"] > 140_000 and len(v.runup_view.src_table.data["rpm"]) > 0


def test_two_pages_views_are_models_of_their_own():
    """Every page is a Bokeh document, and a model belongs to one document only: the
    analysis views of two pages (each with its tables) go into two documents."""
    from bokeh.document import Document

    for cls in (SpectrumView, RunupView):
        docs = []
        for _ in range(2):
            doc = Document()
            doc.add_root(cls().__panel__().get_root(doc))  # raises if a model is another page's
            docs.append({m.id for m in doc.models})
        assert docs[0] and docs[1] and not docs[0] & docs[1]
