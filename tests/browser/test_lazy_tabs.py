"""Tabs built when first opened (issue 17, "a page that opens fast") in real Chromium.

The page's tabs, beyond the five panels and the controls, are built on the server
the first time they are opened, and the dashboard itself is built once the browser
reports the page ready (app/page.py).  A lazily built tab must show the page's
state when it is opened, not the state the page had when it loaded, and a link's
parameters must reach every tab.

Independent truths: the compare tab's Pearson r of K_d and Δa over the window is
the five panels' readout of the same r (both from the run shown); the Diagnostics
tab's indicators of a page whose slider was moved equal those of a fresh page
whose link holds the moved value (same parameters, same seed) and differ from the
defaults' (so that the equality says something).

Each test waits for conditions in the page, never for fixed times.
"""

import re

import pytest
from conftest import Page

pytestmark = pytest.mark.browser

MOVED = 20.0  # e1_um: the default is 10 um
IND = "gc.src('diag-indicators')"


def main_tab(pg, name):
    pg.page.locator(".gc-main-tabs .bk-tab").filter(has_text=re.compile(f"^{re.escape(name)}")).first.click()


def readout_r(pg):
    """r(K_d, Δa) of the five panels' readout."""
    text = pg.wait_text("gc-readout", "r(K_d")
    return float(re.search(r"r\(K_d, Δa\) = ([+\-−]?[0-9.]+)", text).group(1).replace("−", "-"))


def compare_r(pg):
    """The compare tab's r of its two signals (K_d and Δa by default), current run."""
    text = pg.wait_text("gc-cmp-readout", "current run")
    return float(re.search(r"current run r = ([+\-−]?[0-9.]+)", text).group(1).replace("−", "-"))


def indicators(pg):
    """The Diagnostics tab's indicator values, by name, once they have come."""
    pg.wait(f"(() => {{ const s = {IND}; return s && s.data.name && s.data.name.length >= 10 "
            f"&& s.data.value[s.data.name.indexOf('rms')] > 0 }})()", timeout=120_000)
    d = pg.js(f"(() => {{ const d = {IND}.data; return [Array.from(d.name), Array.from(d.value)] }})()")
    return dict(zip(*d))


def move_e1(pg, value):
    before = pg.fingerprint("Kd")
    pg.js(f"gc.widget('gc-w-e1_um').value = {value}")
    pg.wait_changed(before, "Kd", timeout=60_000)
    pg.wait(f"gc.widget('gc-w-e1_um').value === {value}")


def test_each_tab_opened_first_after_a_slider_change_shows_the_current_state(open_page):
    pg = open_page()
    r_loaded = readout_r(pg)
    move_e1(pg, MOVED)
    pg.wait("!gc.text('gc-readout').includes(arg)", arg=f"r(K_d, Δa) = {r_loaded:+.3f}")
    r_now = readout_r(pg)
    assert abs(r_now - r_loaded) > 1e-3  # the move changed what the tabs must show

    # Compare: built now, it shows the run on the panels, not the one of the page's load
    main_tab(pg, "Compare")
    pg.wait("gc.model('gc-cmp-readout') !== null", timeout=60_000)
    assert compare_r(pg) == pytest.approx(r_now, abs=1.5e-3)

    # Diagnostics: the moved value's diagnosis, as a fresh page with it in its link
    main_tab(pg, "Diagnostics")
    moved = indicators(pg)

    # Sweep and Measurement: built at their first click, with their controls
    main_tab(pg, "Sweep")
    pg.page.get_by_text("Fig. 5 (K_d against e)").first.wait_for(timeout=60_000)
    main_tab(pg, "Measurement")
    pg.wait("gc.model('gc-meas-status') !== null", timeout=60_000)
    # the side panel's lessons tab
    pg.page.locator(".gc-side-tabs .bk-tab").filter(has_text="Lessons").first.click()
    pg.wait("gc.model('gc-lessons-text') !== null", timeout=60_000)
    # the five panels are still the moved run's
    main_tab(pg, "Force and acceleration")
    assert readout_r(pg) == pytest.approx(r_now, abs=1e-9)

    # a fresh page whose link holds the moved value: the same diagnosis; the defaults: another
    fresh = open_page(f"e1_um={MOVED:g}")
    main_tab(fresh, "Diagnostics")
    assert indicators(fresh) == pytest.approx(moved, rel=1e-9)
    default = open_page()
    main_tab(default, "Diagnostics")
    assert indicators(default)["rms"] != pytest.approx(moved["rms"], rel=1e-6)


def test_a_links_parameters_reach_every_tab(open_page):
    pg = open_page(f"e1_um={MOVED:g}")
    pg.wait(f"gc.widget('gc-w-e1_um').value === {MOVED:g}")
    r = readout_r(pg)
    other = open_page()  # the defaults: another r, so the link's value is the one in force
    assert readout_r(other) != pytest.approx(r, abs=1e-3)
    main_tab(pg, "Compare")
    assert compare_r(pg) == pytest.approx(r, abs=1.5e-3)
    main_tab(pg, "Sweep")
    pg.page.get_by_text("Fig. 5 (K_d against e)").first.wait_for(timeout=60_000)
    main_tab(pg, "Measurement")
    pg.wait("gc.model('gc-meas-status') !== null", timeout=60_000)
    # and back on the panels, the link's run is still shown
    main_tab(pg, "Force and acceleration")
    assert readout_r(pg) == pytest.approx(r, abs=1e-9)
    assert pg.js("gc.widget('gc-w-e1_um').value") == MOVED


def test_a_slow_browser_gets_its_dashboard(browser, server):
    """A browser whose "ready" report comes late (here: its CPU slowed eight times, as
    on an old classroom laptop, or a server still busy with its first pages) still
    gets the dashboard: it is built when the report comes, not by a timer before it
    (a dashboard built then never reached the browser: a blank page)."""
    ctx = browser.new_context(viewport={"width": 1280, "height": 800})
    try:
        pg = Page(ctx, server.url, cpu_slowdown=8)  # waits for the five plots' data
        assert pg.js("document.querySelectorAll('.gc-opening').length") == 0
        assert pg.js("gc.ys('Kd').length") > 100
        assert not pg.errors, pg.errors
    finally:
        ctx.close()
