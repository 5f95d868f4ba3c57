"""When a drag of C_s ends, the slider, the address and the plots hold one value.

Pages on a slow machine (Chromium's CPU slowed), dragged fast and let go while the
answers of the drag are still coming: once the page is quiet, the C_s the slider shows,
the value of the slider's model, the C_s in the address and the run drawn are the same
(the run drawn: a page opened at the address draws the same numbers).  Under load the
last change of a drag used to stay in Panel's write queue (app.panel_fix): the address
then kept a value from the drag's way.  And a link's zoom
window that starts at the record's first sample is kept as the link has it.
"""

from urllib.parse import parse_qs

import pytest

from app.views import LogSlider
from gearcore import GearboxParams

from conftest import Page

C_S_DEFAULT = GearboxParams().C_s
LO, HI = GearboxParams.param["C_s"].bounds
XR = "gc.doc().get_model_by_name('x_range')"


def _press(pg):
    page = pg.page
    handle = page.locator(".gc-w-C_s .noUi-handle").first
    track = page.locator(".gc-w-C_s .noUi-base").first
    handle.scroll_into_view_if_needed()
    hb, tb = handle.bounding_box(), track.bounding_box()
    pg.drag_from = (hb["x"] + hb["width"] / 2, hb["y"] + hb["height"] / 2)
    pg.track = tb
    page.mouse.move(*pg.drag_from)
    page.mouse.down()


def _move(pg, fraction, k, moves):
    x0, y0 = pg.drag_from
    x1 = pg.track["x"] + fraction * pg.track["width"]
    pg.page.mouse.move(x0 + (x1 - x0) * k / moves, y0)


def _state(pg):
    """(C_s shown beside the slider, C_s of the slider's model, C_s in the address)."""
    shown = float(pg.page.locator(".gc-w-C_s .bk-slider-value").first.inner_text().replace(",", ""))
    model = LogSlider.to_value(pg.js("gc.widget('gc-w-C_s').value"), LO, HI)
    q = parse_qs(pg.js("location.search").lstrip("?"))
    in_address = float(q["C_s"][0]) if q.get("C_s") else C_S_DEFAULT
    return shown, model, in_address


def _quiet(pg, timeout_ms=90_000):
    """Wait until the page is idle and its address holds what the slider shows."""
    waited = 0
    while waited < timeout_ms:
        if pg.js("gc.ready()") and "ready" in pg.text("gc-busy"):
            shown, model, in_address = _state(pg)
            if shown == model == in_address:
                pg.page.wait_for_timeout(2500)  # the readouts and the address settle
                if _state(pg) == (shown, model, in_address):
                    return
        pg.page.wait_for_timeout(250)
        waited += 250


@pytest.mark.parametrize("targets", [((0.82, 0.31, 0.64, 0.12), (0.2, 0.7, 0.45, 0.93))])
def test_fast_drags_on_slow_pages_end_with_one_value(browser, server, open_page, targets):
    contexts = [browser.new_context(viewport={"width": 1500, "height": 1000}) for _ in targets]
    try:
        pages = [Page(ctx, server.url, cpu_slowdown=6) for ctx in contexts]
        moves = 4
        for rnd in range(len(targets[0])):
            # every page dragged at once, let go at once: the answers of the drag still coming
            for pg in pages:
                _press(pg)
            for k in range(1, moves + 1):
                for pg, tg in zip(pages, targets):
                    _move(pg, tg[rnd], k, moves)
            for pg in pages:
                pg.page.mouse.up()
            pg.page.wait_for_timeout(300)
        for i, pg in enumerate(pages):
            _quiet(pg)
            shown, model, in_address = _state(pg)
            assert shown == model == in_address, (i, shown, model, pg.js("location.search"))
        # the run drawn is the address's: a page opened there draws the same numbers
        for pg in pages:
            search = pg.js("location.search")
            other = open_page(search.lstrip("?"))
            assert other.fingerprint("Kd") == pg.fingerprint("Kd"), search
            assert other.fingerprint("Da") == pg.fingerprint("Da"), search
            assert not pg.errors
    finally:
        for ctx in contexts:
            ctx.close()


def test_a_links_zoom_window_at_the_records_start_is_kept(open_page):
    """The address writes the window with six digits: 153.061 is a hair before the record's
    first sample (153.0612 ms); the link's window stays, it is not the whole record."""
    pg = open_page("win=153.061,162.245")
    start, end = pg.js(f"[{XR}.start, {XR}.end]")
    assert start == pytest.approx(153.061, abs=1e-3) and end == pytest.approx(162.245, abs=1e-9)
    assert "153.06–162.25 ms" in pg.text("gc-readout")
    pg.page.wait_for_timeout(2500)  # the address follows the view after 400 ms
    assert "win=153.061%2C162.245" in pg.js("location.search")
