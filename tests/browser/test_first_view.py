"""A readable first view, readable spikes, laptop and phone, and the small things
(issue 11, items 6, 8, 9 and 11).

Truths: the mesh period and z1 of gearcore's own nominal formulas (f_mesh from the
status line), numpy percentiles of the drawn data, gearcore.simulate for the share of
samples with the teeth parted, and the page's geometry in Chromium.
"""

import numpy as np
import pytest

import gearcore

pytestmark = pytest.mark.browser

XR = "gc.doc().get_model_by_name('x_range')"


def x_range(pg):
    return pg.js(f"[{XR}.start, {XR}.end]")


def box(pg, selector):
    return pg.page.locator(selector).first.bounding_box()


def test_first_view_is_3_T_of_settled_running_with_one_click_windows(open_page):
    pg = open_page()
    run = gearcore.simulate()
    t0, T = run.signals["t"][0] * 1e3, run.meta["T"] * 1e3
    pg.wait(f"Math.abs({XR}.start - arg[0]) < 1e-6 && Math.abs({XR}.end - arg[1]) < 1e-6",
            arg=[t0, t0 + 3 * T])
    # one pinion revolution: z1 mesh periods
    pg.page.locator(".gc-win-rev button").first.click()
    z1 = gearcore.GearboxParams().z1
    pg.wait(f"Math.abs({XR}.end - {XR}.start - arg) < 1e-6", arg=z1 * T)
    pg.page.locator(".gc-win-all button").first.click()
    pg.wait(f"Math.abs({XR}.end - arg) < 1e-6", arg=run.signals["t"][-1] * 1e3)
    pg.page.locator(".gc-win-3T button").first.click()
    pg.wait(f"Math.abs({XR}.end - {XR}.start - arg) < 1e-6", arg=3 * T)


def test_wheel_zooms_the_time_axis_from_the_start(open_page):
    pg = open_page()
    pg.page.locator(".gc-win-all button").first.click()
    pg.wait(f"{XR}.end - {XR}.start > 150")
    w0 = x_range(pg)
    y0 = pg.js("[gc.doc().get_model_by_name('fig-Da').y_range.start, gc.doc().get_model_by_name('fig-Da').y_range.end]")
    b = pg.page.locator(".bk-Canvas").nth(2).bounding_box()  # the Δa panel
    pg.page.mouse.move(b["x"] + b["width"] / 2, b["y"] + b["height"] / 2)
    for _ in range(3):
        pg.page.mouse.wheel(0, -200)
    pg.wait(f"{XR}.end - {XR}.start < 0.9 * arg", arg=w0[1] - w0[0])
    y1 = pg.js("[gc.doc().get_model_by_name('fig-Da').y_range.start, gc.doc().get_model_by_name('fig-Da').y_range.end]")
    assert y1 == pytest.approx(y0, rel=0.5)  # x only: y follows the data, not the wheel


def test_overview_strip_is_seen_at_1280x800_and_its_window_can_be_grabbed(open_page):
    pg = open_page()
    pg.page.set_viewport_size({"width": 1280, "height": 800})
    pg.page.wait_for_timeout(300)  # (the layout follows the new size)
    fig = pg.js("""(() => {
      const walk = (v) => { if (v.model.name === 'overview-fig') return v
        for (const c of (v.child_views || [])) { const f = walk(c); if (f) return f } return null }
      for (const root of Object.values(Bokeh.index)) { const v = walk(root); if (v) {
        const r = v.el.getBoundingClientRect(), f = v.frame.bbox
        return {top: r.top, bottom: r.top + v.bbox.height, left: r.left + f.left, width: f.width} } }
      return null })()""")
    assert fig is not None and fig["top"] >= 0 and fig["bottom"] <= 800
    ov = pg.js("[gc.doc().get_model_by_name('overview-fig').x_range.start, "
               "gc.doc().get_model_by_name('overview-fig').x_range.end]")
    w = x_range(pg)
    px = (w[1] - w[0]) / (ov[1] - ov[0]) * fig["width"]
    assert px >= 20  # the shaded window is wide enough to take hold of
    # a click in the strip moves the window there, keeping its width
    target = ov[0] + 0.7 * (ov[1] - ov[0])
    pg.page.mouse.click(fig["left"] + 0.7 * fig["width"], fig["top"] + 60)
    pg.wait(f"Math.abs(({XR}.start + {XR}.end) / 2 - arg[0]) < 0.02 * arg[1]",
            arg=[target, ov[1] - ov[0]])
    assert x_range(pg)[1] - x_range(pg)[0] == pytest.approx(w[1] - w[0], rel=1e-6)


def test_tooth_pair_boundaries_are_told_apart_from_grid_lines(open_page):
    pg = open_page()
    pg.wait("gc.src('teeth').data.x.length > 0")
    looks = pg.js("""(() => { const f = gc.doc().get_model_by_name('fig-Kd');
      const r = f.renderers.find(r => r.data_source && r.data_source.name === 'teeth');
      const g = f.center.find(m => m.type === 'Grid' && m.dimension === 0);
      return {tooth: r.glyph.line_color, dash: JSON.stringify(r.glyph.line_dash),
              grid: g.grid_line_color, gdash: JSON.stringify(g.grid_line_dash)} })()""")
    assert looks["tooth"] != looks["grid"] and looks["dash"] != looks["gdash"]


def test_clip_to_percentiles_is_stated_on_the_axis_and_keeps_the_rest_readable(open_page):
    pg = open_page("faults=%5B%7B%22kind%22%3A%22broken%22%2C%22tooth%22%3A3%7D%5D")
    pg.wait("gc.maxabs('Kd') > 3")
    pg.page.locator(".gc-win-all button").first.click()
    pg.wait(f"{XR}.end - {XR}.start > 150")
    pg.page.locator(".gc-clip button", has_text="A_d").first.click()
    pg.wait("gc.doc().get_model_by_name('fig-Ad').left[0].axis_label.includes('1st–99th')",
            timeout=10_000)
    ad = np.array(pg.js("Array.from(gc.src('lines').data.Ad)"), dtype=float)
    lo, hi = np.percentile(ad[np.isfinite(ad)], [1, 99])
    y = pg.js("[gc.doc().get_model_by_name('fig-Ad').y_range.start, "
              "gc.doc().get_model_by_name('fig-Ad').y_range.end]")
    span = hi - lo
    assert y[0] == pytest.approx(lo - 0.06 * span, rel=1e-3, abs=1e-6)
    assert y[1] == pytest.approx(hi + 0.32 * span, rel=1e-3, abs=1e-6)
    assert np.nanmax(ad) > y[1]  # the broken tooth's spike runs off the clipped axis
    # K_d1 is not clipped: its axis holds every value and says nothing
    k = np.array(pg.js("Array.from(gc.src('lines').data.Kd1)"), dtype=float)
    assert pg.js("gc.doc().get_model_by_name('fig-Kd1').y_range.end") >= np.nanmax(k)
    assert "1st" not in pg.js("gc.doc().get_model_by_name('fig-Kd1').left[0].axis_label")
    # y zoom is in the toolbar
    tools = pg.js("(() => { const out = []; for (const m of gc.doc()._all_models.values())"
                  " if (m.type === 'WheelZoomTool' || m.type === 'BoxZoomTool') out.push(m.type + ':' + m.dimensions);"
                  " return out })()")
    assert "WheelZoomTool:height" in tools and "BoxZoomTool:both" in tools


def test_laptop_layout_nothing_overlaps(open_page):
    pg = open_page()
    pg.page.set_viewport_size({"width": 1280, "height": 800})
    pg.wait_text("gc-readout", "Pearson r")
    pg.page.wait_for_timeout(300)
    parts = [".gc-plot-tools", ".gc-readout", ".gc-legend", ".bk-Canvas"]
    boxes = [box(pg, p) for p in parts]
    for a, b in zip(boxes, boxes[1:]):
        assert a["y"] + a["height"] <= b["y"] + 1, (a, b)
    # the readout's text fits its box (it does not run into the caption under it)
    fits = pg.page.locator(".gc-readout").first.evaluate(
        "(el) => { const d = el.shadowRoot ? el.shadowRoot.querySelector('.bk-clearfix') || el : el;"
        " return [el.scrollHeight, el.clientHeight] }")
    assert fits[0] <= fits[1] + 1
    # the motor-speed label is not cut off
    label = pg.page.locator(".gc-w-n_sync_rpm .bk-slider-title").first
    assert label.evaluate("(el) => el.scrollWidth <= el.clientWidth + 1")


def test_phone_gets_its_own_width_and_full_width_plots(browser, server):
    ctx = browser.new_context(viewport={"width": 390, "height": 844}, is_mobile=True,
                              device_scale_factor=2, has_touch=True)
    try:
        page = ctx.new_page()
        errors = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(server.url)
        page.wait_for_function("window.Bokeh && Bokeh.documents.length && "
                               "Bokeh.documents[0].get_model_by_name('lines')?.data.Kd.length > 0",
                               timeout=60_000)
        meta = page.evaluate("document.querySelector('meta[name=viewport]').content")
        assert "width=device-width" in meta
        assert page.evaluate("window.innerWidth") == 390  # not a shrunken desktop page
        page.wait_for_timeout(500)
        # the controls fold away (the sidebar is off the screen) ...
        page.wait_for_function("!document.getElementById('sidebar').classList.contains('show')",
                               timeout=10_000)
        side = page.locator("#sidebar").first.bounding_box()
        assert side is None or side["width"] <= 1 or side["height"] <= 1
        # ... and the plots stack at the page's width
        canvases = page.locator(".bk-Canvas")
        widths = [canvases.nth(i).bounding_box()["width"] for i in range(canvases.count())]
        assert widths and min(widths) >= 330
        assert errors == []
    finally:
        ctx.close()


def test_small_things_hover_units_and_teeth_parted(open_page):
    pg = open_page()
    before = pg.fingerprint("Kd")
    pg.page.locator(".gc-preset select").select_option("fig4")
    pg.wait_changed(before, "Kd")
    # the hover of a dimensionless panel has no dangling "-" after its value
    tips = pg.js("(() => { const out = []; for (const m of gc.doc()._all_models.values())"
                 " if (m.type === 'HoverTool') out.push(JSON.stringify(m.tooltips)); return out })()")
    assert tips and not any('} -"' in t for t in tips)
    assert any("m/s²" in t for t in tips)
    # teeth parted: the share of the window's samples with F = 0 (simulated here too)
    run = gearcore.simulate(gearcore.preset("fig4"))
    share = float(np.mean(run.signals["F"] == 0.0))
    assert share > 0.005
    pg.page.locator(".gc-win-all button").first.click()
    text = pg.wait_text("gc-readout", "teeth parted")
    pg.wait("gc.text('gc-readout').includes(arg)", arg=f"{100 * share:.1f} %", timeout=10_000)
    assert "of the window" in pg.text("gc-readout")
    # the Pearson readout says how to read it
    assert "rise and fall together" in text


def test_C_s_slider_reaches_0_5_50_and_500(open_page):
    pg = open_page()
    lo, hi = gearcore.GearboxParams.param["C_s"].bounds  # read from the declaration
    handle = pg.page.locator(".gc-w-C_s .noUi-handle").first
    track = pg.page.locator(".gc-w-C_s .noUi-base").first
    handle.scroll_into_view_if_needed()
    for target in (500.0, 50.0, 5.0, 0.0):
        tb, hb = track.bounding_box(), handle.bounding_box()
        # where the log-like scale puts the value: u = log10(1 + v), from 0 to log10(1 + hi)
        frac = np.log10(1 + target) / np.log10(1 + hi)
        pg.page.mouse.move(hb["x"] + hb["width"] / 2, hb["y"] + hb["height"] / 2)
        pg.page.mouse.down()
        pg.page.mouse.move(tb["x"] + frac * tb["width"] - (1 if target == 0 else 0),
                           hb["y"] + hb["height"] / 2, steps=5)
        pg.page.mouse.up()
        value = pg.page.locator(".gc-w-C_s .bk-slider-value").first
        pg.page.wait_for_function("([el, v]) => Number(el.textContent.replace(/,/g, '')) === v",
                                  arg=[value.element_handle(), target], timeout=10_000)
        if target == gearcore.GearboxParams.param["C_s"].default:  # the address holds changes only
            pg.page.wait_for_function("() => !location.search.includes('C_s=')", timeout=10_000)
        else:
            pg.page.wait_for_function("(v) => location.search.includes(v)",
                                      arg="C_s=" + repr(target), timeout=10_000)
    assert lo == 0.0
