"""A link holds the whole view (issue 11, item 10): zoom window, pinned reference,
open tab, lesson step and compare choices; opened again it gives the same Pearson r.
And the data files offer the window shown beside the whole record.
"""

import numpy as np
import pytest
from conftest import JS_HELPERS, Page

pytestmark = pytest.mark.browser


class TabPage(Page):
    """A page opened on a tab other than the five panels (whose data is then not in the
    page until that tab is shown): ready once the compare view holds data."""

    def __init__(self, context, url):
        self.context = context
        self.page = context.new_page()
        self.errors, self.warnings = [], []
        self.page.on("console", self._console)
        self.page.on("pageerror", lambda e: self.errors.append(f"pageerror: {e}"))
        self.page.add_init_script(JS_HELPERS)
        self.page.goto(url)
        self.wait("!!gc.src('compare') && gc.src('compare').data.a.length > 100", timeout=60_000)

XR = "gc.doc().get_model_by_name('x_range')"


def test_a_link_restores_window_reference_tab_and_the_same_pearson_r(open_page, browser, server):
    pg = open_page()
    pg.page.locator(".gc-pin button").first.click()
    pg.wait("gc.src('refs').data.x.length > 0 && gc.src('refs').data.x.length === gc.src('lines').data.x.length")
    before = pg.fingerprint("Kd")
    pg.page.locator(".gc-fault-kind select").select_option(label="broken")
    pg.wait_changed(before, "Kd")
    pg.js(f"{XR}.setv({{start: 160.0, end: 175.5}})")
    pg.wait("gc.text('gc-readout').includes('160–175.5')", timeout=10_000)
    # the reference's samples sent for this window (and its margin), as the link's page gets them
    ref_print = pg.js("gc.src('refs').data.Kd.reduce((s, v, i) => s + v * (1 + i % 7), 0)")
    pg.page.locator(".gc-clip button", has_text="K_d1").first.click()
    pg.page.get_by_text("Compare (overlay)", exact=True).first.click()
    pg.wait("!!gc.src('compare') && gc.src('compare').data.a.length > 100", timeout=30_000)
    pg.page.locator(".gc-cmp-b select").select_option(label="Δv [m/s]")
    pg.wait("gc.text('gc-cmp-readout').includes('K_d, Δv')", timeout=10_000)
    pg.page.wait_for_function("() => location.search.includes('tab=compare') && "
                              "location.search.includes('cmp=Kd%2CDv') && "
                              "location.search.includes('ref.') && location.search.includes('win=160')",
                              timeout=15_000)
    r_text = pg.page.locator(".gc-cmp-readout").first.inner_text()
    search = pg.page.evaluate("location.search")

    ctx = browser.new_context(viewport={"width": 1500, "height": 1000})
    try:
        other = TabPage(ctx, server.url + search)
        _same_view(other, r_text, ref_print)
        assert other.errors == []
    finally:
        ctx.close()


def _same_view(other, r_text, ref_print):
    other.wait("gc.text('gc-cmp-readout').includes('pinned reference: r =')", timeout=60_000)
    assert other.js(f"[{XR}.start, {XR}.end]") == pytest.approx([160.0, 175.5], abs=1e-9)
    assert other.page.locator(".gc-cmp-readout").first.inner_text() == r_text
    assert other.js("gc.model('gc-main-tabs').active") == 1
    # the reference is the pinned run (solved again from its parameters), the clip is kept
    other.page.get_by_text("Force and acceleration", exact=True).first.click()
    other.wait("gc.src('refs') && gc.src('refs').data.x.length > 0 && gc.src('refs').data.x.length === gc.src('lines').data.x.length",
               timeout=30_000)
    assert other.js("gc.src('refs').data.Kd.reduce((s, v, i) => s + v * (1 + i % 7), 0)") == \
        pytest.approx(ref_print, rel=1e-12)
    assert "1st" in other.js("gc.doc().get_model_by_name('fig-Kd1').left[0].axis_label")
    assert other.js("gc.widget('gc-fault-kind').value") == "broken"


def test_a_link_holds_the_lesson_step(open_page):
    pg = open_page()
    pg.page.get_by_text("Lessons", exact=True).first.click()
    pg.page.get_by_role("button", name="Start").first.click()
    pg.wait_text("gc-lessons-text", "Lesson 1 of 13", timeout=20_000)
    pg.page.get_by_role("button", name="Next ▶").first.click()
    pg.wait_text("gc-lessons-text", "Lesson 2 of 13", timeout=20_000)
    pg.wait_text("gc-status", "at resonance", timeout=20_000)
    pg.page.wait_for_function("() => location.search.includes('lesson=fig3')", timeout=15_000)
    search = pg.page.evaluate("location.search")
    other = open_page(search.lstrip("?"))
    other.wait_text("gc-lessons-text", "Lesson 2 of 13", timeout=20_000)
    other.wait_text("gc-status", "at resonance", timeout=20_000)
    assert other.js("gc.model('gc-side-tabs').active") == 1


def _download(pg, cls, tmp_path, name):
    with pg.page.expect_download() as dl:
        pg.page.locator(f".{cls} button, .{cls} a").first.click()
    path = tmp_path / name
    dl.value.save_as(path)
    return path


def test_csv_and_npz_offer_the_window_shown(open_page, tmp_path):
    pg = open_page()
    pg.js(f"{XR}.setv({{start: 170.0, end: 180.0}})")
    pg.wait("gc.text('gc-readout').includes('170–180')", timeout=10_000)
    whole = np.loadtxt(_download(pg, "gc-dl-csv", tmp_path, "whole.csv"), delimiter=",", skiprows=2)
    assert len(whole) == 7680
    pg.page.locator(".gc-dl-range button", has_text="window shown").first.click()
    pg.wait("gc.model('gc-dl-range').active === 1")
    part = np.loadtxt(_download(pg, "gc-dl-csv", tmp_path, "win.csv"), delimiter=",", skiprows=2)
    t_ms = whole[:, 0] * 1e3
    inside = whole[(t_ms >= 170.0) & (t_ms <= 180.0)]
    np.testing.assert_array_equal(part, inside)
    npz = np.load(_download(pg, "gc-dl-npz", tmp_path, "win.npz"))
    np.testing.assert_allclose(npz["t"], inside[:, 0], rtol=0, atol=0)
