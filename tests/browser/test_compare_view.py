"""The comparison itself (issue 11, items 5 and 7): the compare tab's overlay of two
signals, normalised, with their Pearson r; the difference current minus pinned; the
pinned reference drawn visibly, and A_d of both runs with one A.

Independent truths: Pearson r and z-scores recomputed in the page from the data the
plots hold, and the pinned run's A_d recomputed by gearcore.simulate with A fixed.
"""

import numpy as np
import pytest

import gearcore

pytestmark = pytest.mark.browser

# Pearson r and z-score moments in the page, from plain arrays (not the server's code)
JS_STATS = """
window.st = {
  r(a, b) {
    let n = 0, sa = 0, sb = 0
    for (let i = 0; i < a.length; i++) if (isFinite(a[i]) && isFinite(b[i])) { n++; sa += a[i]; sb += b[i] }
    const ma = sa / n, mb = sb / n; let cab = 0, caa = 0, cbb = 0
    for (let i = 0; i < a.length; i++) if (isFinite(a[i]) && isFinite(b[i])) {
      cab += (a[i] - ma) * (b[i] - mb); caa += (a[i] - ma) ** 2; cbb += (b[i] - mb) ** 2 }
    return cab / Math.sqrt(caa * cbb)
  },
  moments(a) {
    const v = Array.from(a).filter(isFinite), n = v.length, m = v.reduce((s, x) => s + x, 0) / n
    return [m, Math.sqrt(v.reduce((s, x) => s + (x - m) ** 2, 0) / n)]
  },
  inWindow(name) {
    const s = gc.src('lines').data, r = gc.doc().get_model_by_name('x_range'), out = []
    for (let i = 0; i < s.x.length; i++) if (s.x[i] >= r.start && s.x[i] <= r.end) out.push(s[name][i])
    return out
  },
}
"""


def open_compare(pg):
    pg.page.get_by_text("Compare (overlay)", exact=True).first.click()
    pg.wait("!!gc.src('compare') && gc.src('compare').data.a.length > 100", timeout=30_000)


def shown_r(pg):
    """The current run's r written in the compare tab's readout."""
    text = pg.page.locator(".gc-cmp-readout .gc-cmp-r").first.inner_text()
    return float(text.split("=")[1])


def test_compare_overlays_two_normalised_signals_with_their_pearson_r(open_page):
    pg = open_page()
    pg.page.evaluate(JS_STATS)
    # the raw K_d and Δa of the window, from the five panels' data
    r_raw = pg.js("st.r(st.inWindow('Kd'), st.inWindow('Da'))")
    open_compare(pg)
    pg.page.evaluate(JS_STATS)
    # both are z-scores over the window: mean 0 and standard deviation 1
    for col in ("a", "b"):
        m, sd = pg.js(f"st.moments(gc.src('compare').data.{col})")
        assert abs(m) < 1e-3 and sd == pytest.approx(1.0, abs=1e-3)
    # the normalisation is stated on the page, and r is the raw signals' r
    assert "z-score" in pg.js("gc.doc().get_model_by_name('fig-compare').left[0].axis_label")
    assert "standard deviation" in pg.page.get_by_text("Normalisation:", exact=False).first.inner_text()
    pg.page.locator(".gc-cmp-r").first.wait_for(timeout=10_000)
    assert shown_r(pg) == pytest.approx(r_raw, abs=1.5e-3)
    assert shown_r(pg) == pytest.approx(pg.js("st.r(gc.src('compare').data.a, gc.src('compare').data.b)"),
                                        abs=1.5e-3)
    # any two of the five: Δv against K_d1
    pg.page.locator(".gc-cmp-a select").select_option(label="Δv [m/s]")
    pg.page.locator(".gc-cmp-b select").select_option(label="K_d1 [-]")
    pg.wait("gc.text('gc-cmp-readout').includes('Δv, K_d1')", timeout=10_000)
    assert shown_r(pg) == pytest.approx(pg.js("st.r(gc.src('compare').data.a, gc.src('compare').data.b)"),
                                        abs=1.5e-3)


def test_difference_view_is_current_minus_pinned(open_page):
    pg = open_page()
    pg.page.locator(".gc-pin button").first.click()
    pg.wait("gc.src('refs').data.x.length > 0 && gc.src('refs').data.x.length === gc.src('lines').data.x.length")
    before = pg.fingerprint("Da")
    pg.page.locator(".gc-fault-kind select").select_option(label="broken")
    pg.wait_changed(before, "Da")
    pg.page.evaluate(JS_STATS)
    # the same sample times in both steady runs: current minus pinned, sample by sample
    expect = pg.js("(() => { const s = gc.src('lines').data, r = gc.src('refs').data, "
                   "w = gc.doc().get_model_by_name('x_range'), out = [];"
                   "for (let i = 0; i < s.x.length; i++) if (s.x[i] >= w.start && s.x[i] <= w.end)"
                   " out.push([s.x[i], s.Da[i] - r.Da[i]]); return out })()")
    open_compare(pg)
    pg.wait("gc.src('compare-diff').data.y.length > 100", timeout=10_000)
    got = pg.js("(() => { const d = gc.src('compare-diff').data; return [Array.from(d.x), Array.from(d.y)] })()")
    ex = np.array(expect)
    y = np.interp(ex[:, 0], got[0], got[1])
    assert np.max(np.abs(ex[:, 1])) > 10  # the broken tooth changes Δa
    np.testing.assert_allclose(y, ex[:, 1], rtol=1e-4, atol=1e-3 * np.max(np.abs(ex[:, 1])))
    assert "current - pinned" in pg.js("gc.doc().get_model_by_name('fig-compare-diff').title.text")
    # the reference's r is shown beside the current one
    assert "pinned reference: r = " in pg.text("gc-cmp-readout")


def test_pinned_reference_is_drawn_on_top_in_another_colour_and_with_the_same_A(open_page):
    pg = open_page()
    pg.page.locator(".gc-pin button").first.click()
    pg.wait("gc.src('refs').data.x.length > 0 && gc.src('refs').data.x.length === gc.src('lines').data.x.length")
    before = pg.fingerprint("Ad")
    pg.page.locator(".gc-fault-kind select").select_option(label="cracked (reduced stiffness)")
    pg.wait_changed(before, "Ad")
    # drawn after (over) the current run, in another colour
    order = pg.js("""(() => { const f = gc.doc().get_model_by_name('fig-Kd'), out = {};
      f.renderers.forEach((r, i) => { if (r.data_source && r.data_source.name) out[r.data_source.name] = [i, r.glyph.line_color] });
      return out })()""")
    assert order["refs"][0] > order["lines"][0] and order["refs"][1] != order["lines"][1]
    # A_d of both with the cracked run's A: the healthy run solved with that A fixed
    cracked = gearcore.GearboxParams(faults=[{"kind": "stiffness", "tooth": 3, "factor": 0.25}])
    A = gearcore.simulate(cracked).meta["A"]
    healthy = gearcore.simulate(gearcore.GearboxParams()).meta["A"]
    assert abs(A - healthy) > 1.0  # auto gives the runs different constants
    truth_run = gearcore.simulate(gearcore.GearboxParams(A=A))
    drawn = np.array(pg.js("Array.from(gc.src('refs').data.Ad)"), dtype=float)
    # the samples sent (the window and a margin): from the record's sample at refs.x[0]
    k = int(np.searchsorted(truth_run.signals["t"] * 1e3, pg.js("gc.src('refs').data.x[0]") - 1e-9))
    np.testing.assert_allclose(drawn, truth_run.signals["Ad"][k:k + len(drawn)], rtol=2e-5, atol=1e-6)
    # and the A in use is on the page, with the pinned run's own
    # (the readout follows the answers once they pause: wait for the new run's A)
    readout = pg.wait_text("gc-readout", f"A = {A:.4g} N m (auto)")
    assert f"A = {A:.4g} N m (auto)" in readout and f"{healthy:.4g} N m" in readout
