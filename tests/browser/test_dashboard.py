"""The dashboard as a user sees it: Playwright driving Debian's Chromium.

Each test waits for conditions in the page (the data of the Bokeh sources, the
message box), never for fixed times.
"""

import os
import signal
import struct

import pytest

pytestmark = pytest.mark.browser


def drag_slider(pg, cls, fraction, steps=12):
    """Drag the handle of slider `.cls` to `fraction` of its track, like a user."""
    page = pg.page
    handle = page.locator(f".{cls} .noUi-handle").first
    track = page.locator(f".{cls} .noUi-base").first
    handle.scroll_into_view_if_needed()
    hb, tb = handle.bounding_box(), track.bounding_box()
    x0, y0 = hb["x"] + hb["width"] / 2, hb["y"] + hb["height"] / 2
    # overshoot the ends so that 0 and 1 reach the bounds
    x1 = tb["x"] + (fraction * 1.2 - 0.1) * tb["width"]
    page.mouse.move(x0, y0)
    page.mouse.down()
    for k in range(1, steps + 1):
        page.mouse.move(x0 + (x1 - x0) * k / steps, y0)
    page.mouse.up()


def drag_C_s_and_wait_for_Da(pg, fraction):
    """Drag the C_s slider to `fraction` of its track and wait until Δa's data changes."""
    before = pg.fingerprint("Da")
    drag_slider(pg, "gc-w-C_s", fraction)
    pg.wait_changed(before, "Da")


def slider_shows(pg, cls):
    """The value a slider writes beside its title (the C_s slider's position is log-like)."""
    return float(pg.page.locator(f".{cls} .bk-slider-value").first.inner_text().replace(",", ""))


def wait_slider_shows(pg, cls, value, timeout=10_000):
    pg.page.wait_for_function(
        "([el, v]) => Number(el.textContent.replace(/,/g, '')) === v",
        arg=[pg.page.locator(f".{cls} .bk-slider-value").first.element_handle(), value],
        timeout=timeout)


def choose_fault(pg, label):
    pg.page.locator(".gc-fault-kind select").select_option(label=label)


def test_page_loads_with_five_plots_and_no_console_errors(open_page):
    pg = open_page()
    names = pg.js("['Kd','Da','Dv','Kd1','Ad'].map(n => gc.src('lines').data[n].length)")
    assert all(n == 7680 for n in names)  # the steady view at full resolution
    assert pg.page.locator("canvas").count() >= 5
    assert all(pg.js(f"!!gc.doc().get_model_by_name('fig-{n}')") for n in ("Kd", "Da", "Dv", "Kd1", "Ad"))
    status = pg.wait_text("gc-status", "under resonance", timeout=10_000)
    assert "326.7 Hz" in status and "N = f_mesh/f_n = 0.14" in status
    pg.wait_text("gc-readout", "r(K_d, Δa)", timeout=10_000)
    # widgets come from GearboxParams: unit in the label, doc as the tooltip
    assert pg.js("gc.widget('gc-w-C_s').title") == "C_s [N m s/rad]"
    assert "coupling" in pg.page.locator(".gc-w-C_s").first.get_attribute("title")
    # the page's changes to how Bokeh draws (app.views.CSS_LOOKUP_OFF) all took hold
    pg.wait("window.__gearcore_draw_patched === true", timeout=10_000)
    assert pg.warnings == []


def test_moving_the_C_s_slider_changes_Da(open_page):
    pg = open_page()
    drag_C_s_and_wait_for_Da(pg, 0.0)
    pg.wait("gc.widget('gc-w-C_s').value === 0")


def test_overview_strip_follows_the_last_answer_of_a_drag(open_page):
    # during a drag the strip is left out of the redraws; it must catch up with the last one
    pg = open_page()
    pg.wait("gc.ready()")
    before = pg.fingerprint("Kd")
    drag_slider(pg, "gc-w-C_s", 0.0, steps=30)
    pg.wait_changed(before, "Kd")
    pg.wait("gc.widget('gc-w-C_s').value === 0")
    # the strip is peak-preserving: its extremes are those of the K_d plot (same samples)
    pg.wait("(() => { const y = Array.from(gc.src('overview').data.y), k = gc.ys('Kd');"
            " return y.length > 100 && Math.max(...y) === Math.max(...k) &&"
            " Math.min(...y) === Math.min(...k) })()", timeout=10_000)


def test_broken_tooth_shows_its_disturbance(open_page):
    pg = open_page()
    healthy = pg.js("gc.maxabs('Kd')")
    assert healthy < 2.0
    choose_fault(pg, "broken")
    pg.wait("gc.maxabs('Kd') > 3 * arg", arg=healthy)
    # the disturbance is at the broken tooth (3 by default): the peak sample's tooth is 3 or 4
    tooth = pg.js("(() => { const s = gc.src('lines').data; let k = 0;"
                  "for (let i = 0; i < s.Kd.length; i++) if (Math.abs(s.Kd[i]) > Math.abs(s.Kd[k])) k = i;"
                  "return s.tooth[k] })()")
    assert tooth in (3, 4)


def _png_size(data):
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    w, h = struct.unpack(">II", data[16:24])
    return w, h


def test_png_export_is_a_png_of_the_grid(open_page, tmp_path):
    pg = open_page()
    with pg.page.expect_download(timeout=90_000) as dl:
        pg.page.locator(".gc-dl-png button, .gc-dl-png a").first.click()
    path = tmp_path / "plots.png"
    dl.value.save_as(path)
    w, h = _png_size(path.read_bytes())
    assert w >= 1000 and h >= 5 * 150  # five panels and a caption


def test_link_with_parameters_restores_them(open_page):
    pg = open_page("C_s=0.0&e1_um=20.0&faults=%5B%7B%22kind%22%3A%22broken%22%2C%22tooth%22%3A5%7D%5D")
    pg.wait("gc.widget('gc-w-C_s').value === 0 && gc.widget('gc-w-e1_um').value === 20")
    pg.wait("gc.widget('gc-fault-kind').value === 'broken' && gc.widget('gc-fault-tooth').value === 5")
    assert pg.js("gc.maxabs('Kd')") > 3
    # and the page's own URL holds the parameters the user then changes
    drag_slider(pg, "gc-w-l_um", 0.2)
    pg.page.wait_for_function("() => location.search.includes('l_um=')", timeout=10_000)
    assert "C_s=0.0" in pg.page.evaluate("location.search")


def test_full_run_from_a_link_shows_four_periods_and_zooms(open_page):
    pg = open_page("scenario=full")
    pg.wait("JSON.stringify(gc.periods()) === '[1,2,3,4]'")
    n_all = pg.js("gc.src('lines').data.Da.length")
    # reduced per pixel: the union of each signal's 2,000 peak-preserving samples
    assert n_all <= 10_000
    # zoom into 20 ms of period 4: full resolution there
    pg.js("(() => { const r = gc.doc().get_model_by_name('x_range'); r.setv({start: 3000, end: 3020}) })()")
    pg.wait("(() => { const x = gc.src('lines').data.x; return x.length > 500 && x[0] >= 2990 && "
            "x[x.length - 1] <= 3030 })()")
    dx = pg.js("(() => { const x = gc.src('lines').data.x; return x[2] - x[1] })()")
    assert dx == pytest.approx(3.0612244897959183 / 128, rel=1e-3)


def test_full_run_shows_the_overview_strip(open_page):
    pg = open_page("scenario=full")
    pg.wait("JSON.stringify(gc.periods()) === '[1,2,3,4]'")
    # the strip holds K_d over the whole run (0 to 3.5 s of the defaults) ...
    pg.wait("(() => { const x = gc.src('overview').data.x; return x.length > 500 && x[0] < 1 && "
            "x[x.length - 1] > 3400 })()", timeout=15_000)
    # ... its four period labels, and it is drawn: its view painted, at a real size
    pg.wait("gc.src('overview-labels').data.text.length === 4")
    box = pg.js("""(() => {
      const walk = (v) => {
        if (v.model.name === 'overview-fig') return v
        for (const c of (v.child_views || [])) { const f = walk(c); if (f) return f }
        return null }
      for (const root of Object.values(Bokeh.index)) {
        const v = walk(root)
        if (v) return {w: v.bbox.width, h: v.bbox.height, done: v.has_finished()} }
      return null })()""")
    assert box is not None and box["w"] > 300 and box["h"] > 60 and box["done"]


def test_out_of_range_url_value_gives_a_message_and_page_stays_usable(open_page):
    pg = open_page("C_s=999999")
    msg = pg.wait_message("C_s", timeout=20_000)
    assert "out of range" in msg
    wait_slider_shows(pg, "gc-w-C_s", 50)  # the default
    before = pg.fingerprint("Kd")
    choose_fault(pg, "broken")
    pg.wait_changed(before, "Kd")


def test_killing_a_worker_mid_run_gives_a_message_and_next_change_works(open_page, server):
    # a long full run (about 40 s of simulated time) so that the kill lands mid-run
    pg = open_page("scenario=full&t_runup=10.0&t_free=10.0&t_ramp=10.0&t_const=10.0")
    # the first run may be answered already; start a new long one and kill it
    pg.wait("gc.ready()")
    before = pg.fingerprint("Kd")
    choose_fault(pg, "broken")
    pg.wait_text("gc-busy", "full run", timeout=20_000)  # the progress bar of the full run
    pids = server.workers()
    assert pids
    for pid in pids:
        os.kill(pid, signal.SIGKILL)
    pg.wait_message("stopped unexpectedly", timeout=30_000)
    assert pg.fingerprint("Kd") == before  # the last good plots are kept
    pg.wait("gc.widget('gc-fault-kind').value === 'broken'")  # and the settings
    # the next change succeeds
    pg.page.locator(".gc-scenario button", has_text="steady").click()
    pg.wait_changed(before, "Kd", timeout=60_000)
    pg.wait("!gc.text('gc-message').includes('stopped unexpectedly')", timeout=20_000)
    assert pg.js("gc.maxabs('Kd')") > 3


def test_two_sessions_do_not_see_each_others_runs(open_page):
    a = open_page()
    b = open_page()
    fa, fb = a.fingerprint("Kd"), b.fingerprint("Kd")
    assert fa == fb
    choose_fault(a, "broken")
    a.wait("gc.maxabs('Kd') > 3")
    drag_slider(b, "gc-w-C_s", 0.0)
    b.wait_changed(fb, "Kd")
    # give any crossed wire time to show, then check both are still their own
    a.page.wait_for_timeout(500)
    assert b.js("gc.maxabs('Kd')") < 3
    assert slider_shows(a, "gc-w-C_s") == 50
    assert a.js("gc.maxabs('Kd')") > 3
    assert b.js("gc.widget('gc-fault-kind').value") == "none"


def test_pin_as_reference_overlays_the_run_in_grey_until_cleared(open_page):
    pg = open_page()
    assert pg.js("gc.src('refs').data.x.length") == 0
    pg.page.locator(".gc-pin button").first.click()
    pg.wait("gc.src('refs').data.x.length === 7680")
    drag_C_s_and_wait_for_Da(pg, 0.0)
    # the grey curve is still the pinned run, the blue one the new run
    assert pg.js("gc.src('refs').data.Kd.length") == 7680
    assert pg.js("(() => { const a = gc.src('refs').data.Da, b = gc.src('lines').data.Da;"
                 "let d = 0; for (let i = 0; i < a.length; i++) d += Math.abs(a[i] - b[i]); return d })()") > 0
    pg.page.locator(".gc-unpin button").first.click()
    pg.wait("gc.src('refs').data.x.length === 0")


def upload(pg, cls, name, data):
    """Give the upload widget `.cls` (a FileDropper: FilePond's file input) a file."""
    pg.page.locator(f".{cls} input[type=file]").set_input_files(
        files=[{"name": name, "mimeType": "application/json", "buffer": data}])


def test_load_parameters_file_and_a_bad_file_changes_nothing(open_page):
    import json

    pg = open_page()
    good = json.dumps({"C_s": 0.0, "faults": [{"kind": "broken", "tooth": 7}]}).encode()
    upload(pg, "gc-load", "params.json", good)
    pg.wait("gc.widget('gc-w-C_s').value === 0 && gc.maxabs('Kd') > 3")
    pg.wait("gc.widget('gc-fault-tooth').value === 7")
    assert "params.json" in pg.wait_message("Loaded the parameters")
    shown = pg.fingerprint("Kd")
    upload(pg, "gc-load", "bad.json", b'{"C_s": 500000}')  # out of range
    assert "C_s" in pg.wait_message("Nothing was changed")
    upload(pg, "gc-load", "broken.json", b'{"C_s": 50,')  # malformed
    assert "broken.json" in pg.wait_message("broken.json")
    upload(pg, "gc-load", "deep.json", b'{"faults": ' + b"[" * 100_000 + b"]" * 100_000 + b"}")
    assert "Nothing was changed" in pg.wait_message("deep.json")
    assert pg.js("gc.widget('gc-w-C_s').value") == 0 and pg.fingerprint("Kd") == shown


def test_uploading_a_file_of_several_mb_gives_a_message_and_the_page_stays_usable(open_page):
    from gearcore.model.params import MAX_PARAMS_FILE_BYTES

    pg = open_page()
    # 5 MB: over the server's websocket message limit (4 MiB, as in the Docker image), so
    # sent in one message it would close the connection; the widget refuses it unsent
    upload(pg, "gc-load", "big.json", b'{"C_s": 10' + b" " * 5_000_000 + b"}")
    status = pg.page.locator(".gc-load .filepond--file-status").first
    status.wait_for(timeout=10_000)
    pg.page.wait_for_function("(el) => el.textContent.includes('Maximum file size is 1 MB')",
                              arg=status.element_handle(), timeout=10_000)
    assert "too large" in status.inner_text()
    drag_C_s_and_wait_for_Da(pg, 0.0)  # the page still draws
    pg.wait("gc.widget('gc-w-C_s').value === 0")
    # a page that skips the browser's check: the server drops the file after its limit
    pg.js("gc.model('gc-load').max_file_size = null")
    upload(pg, "gc-load", "big2.json", b'{"C_s": 10' + b" " * 1_500_000 + b"}")
    msg = pg.wait_message("big2.json")
    assert str(MAX_PARAMS_FILE_BYTES) in msg and "Nothing was changed" in msg
    drag_C_s_and_wait_for_Da(pg, 0.5)


def test_sweep_tab_loads_a_sweep_file_and_refuses_a_bad_or_large_one(open_page):
    import io

    import pyarrow as pa
    import pyarrow.parquet as pq

    pg = open_page()
    pg.page.get_by_text("Sweep", exact=True).first.click()
    pg.page.locator(".gc-sweep-load input[type=file]").wait_for(state="attached", timeout=20_000)
    buf = io.BytesIO()
    pq.write_table(pa.table({"point": [0, 1, 2], "status": ["ok"] * 3,
                             "e1_um": [0.0, 10.0, 20.0], "Kd_max": [1.1, 1.4, 1.9]}), buf)

    def send(name, data):  # browsers give .parquet files no type
        pg.page.locator(".gc-sweep-load input[type=file]").set_input_files(
            files=[{"name": name, "mimeType": "", "buffer": data}])


    send("e.parquet", buf.getvalue())
    pg.wait_text("gc-sweep-status", "e.parquet: 3 rows")
    send("notes.parquet", b"not a table")
    pg.wait_text("gc-sweep-status", "Not a sweep table")
    send("huge.parquet", b"\0" * 12_000_000)  # over the 10 MB of a sweep file
    pg.page.locator(".gc-sweep-load .filepond--file-status").filter(
        has_text="Maximum file size is 10 MB").first.wait_for(timeout=20_000)
    # clear the refused file before leaving the tab: FilePond, taken down with a refused
    # file still in its box, reads that file after it is gone (a console error of its own)
    pg.page.locator(".gc-sweep-load .filepond--action-remove-item").first.click()
    pg.page.locator(".gc-sweep-load .filepond--item").first.wait_for(state="detached",
                                                                      timeout=10_000)
    pg.page.get_by_text("Force and acceleration", exact=True).first.click()
    drag_C_s_and_wait_for_Da(pg, 0.0)  # the page still draws


def test_parameters_and_data_downloads(open_page, tmp_path):
    import gearcore

    pg = open_page("C_s=12.0")
    with pg.page.expect_download() as dl:
        pg.page.locator(".gc-dl-json button, .gc-dl-json a").first.click()
    path = tmp_path / "p.json"
    dl.value.save_as(path)
    assert gearcore.GearboxParams.from_json(path).C_s == 12.0  # what gearcore simulate --params reads
    with pg.page.expect_download() as dl:
        pg.page.locator(".gc-dl-csv button, .gc-dl-csv a").first.click()
    path = tmp_path / "run.csv"
    dl.value.save_as(path)
    lines = path.read_text().splitlines()
    assert lines[1].startswith("t,Kd,Da,Dv,Kd1,Ad") and len(lines) == 2 + 7680


def test_time_axis_in_mesh_periods_and_a_preset(open_page):
    pg = open_page()
    pg.page.locator(".gc-xunit button", has_text="mesh periods").click()
    # the first view's window, 3 mesh periods from the start of the steady record (50 T)
    pg.wait("(() => { const r = gc.doc().get_model_by_name('x_range'); "
            "return Math.abs(r.start - 50) < 0.01 && Math.abs(r.end - 53) < 0.01 })()")
    pg.page.locator(".gc-preset select").select_option("chaari2012")
    status = pg.wait_text("gc-status", "1470 rpm", timeout=30_000)
    assert "490 Hz" in status
    pg.wait("gc.widget('gc-w-C_s').value === 0")  # the preset's coupling damping
    drag_slider(pg, "gc-w-C_s", 0.9)
    pg.page.wait_for_function("(el) => Number(el.textContent.replace(/,/g, '')) > 500",
                              arg=pg.page.locator(".gc-w-C_s .bk-slider-value").first.element_handle(),
                              timeout=10_000)
    pg.page.locator(".gc-reset button").first.click()  # back to the preset's values
    pg.wait("gc.widget('gc-w-C_s').value === 0")
    pg.page.locator(".gc-preset select").select_option("default")
    pg.wait_text("gc-status", "980 rpm", timeout=30_000)


def test_diagnostics_tab_shows_the_average_and_indicators_of_the_current_gearbox(open_page):
    pg = open_page("C_s=0.0")
    pg.page.get_by_text("Diagnostics", exact=True).first.click()
    pg.wait("(() => { const s = gc.src('diag-indicators'); return s && s.data.name && "
            "s.data.name.length >= 10 })()", timeout=60_000)
    names = pg.js("Array.from(gc.src('diag-indicators').data.name)")
    assert {"fm4", "na4", "m6a"} <= set(names)
    # the indicators are numbers, and the baseline column is filled
    vals = pg.js("Array.from(gc.src('diag-indicators').data.value)")
    assert all(v is not None for v in vals)
    assert pg.js("gc.src('diag-average').data.tsa.length") > 100
    # back to the plots: the five panels are still live
    pg.page.get_by_text("Force and acceleration", exact=True).first.click()
    drag_C_s_and_wait_for_Da(pg, 0.5)


def test_lessons_load_the_figure_presets_in_order_and_outline_the_plot_that_matters(open_page):
    pg = open_page()
    pg.page.get_by_text("Lessons", exact=True).first.click()
    pg.page.get_by_role("button", name="Start").first.click()
    pg.wait_text("gc-lessons-text", "Lesson 1 of 13: Fig. 2", timeout=20_000)
    pg.wait("gc.doc().get_model_by_name('fig-Kd').outline_line_color === '#e67e22'")
    # the step's window: three mesh periods, in mesh periods T
    pg.wait("(() => { const r = gc.doc().get_model_by_name('x_range'); "
            "return Math.abs(r.start - 50) < 1e-6 && Math.abs(r.end - 53) < 1e-6 })()")
    assert pg.js("gc.doc().get_model_by_name('fig-Da').outline_line_color") != "#e67e22"
    before = pg.fingerprint("Kd")
    pg.page.get_by_role("button", name="Next ▶").first.click()
    pg.wait_text("gc-lessons-text", "Lesson 2 of 13: Fig. 3", timeout=20_000)
    pg.wait_changed(before, "Kd")  # fig3's run is drawn: at resonance
    pg.wait_text("gc-status", "at resonance", timeout=20_000)
    pg.page.get_by_role("button", name="Leave lessons").first.click()
    pg.wait("gc.doc().get_model_by_name('fig-Kd').outline_line_color !== '#e67e22'")
