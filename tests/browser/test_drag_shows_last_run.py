"""A fast drag of C_s ends with the plots and the readout showing the last value's run.

The slider's model is given a new position every animation frame (as dragging the
handle does, faster than the answers come), then let go.  Once the page is quiet, the
five lines hold, sample for sample, the run of the C_s the slider shows, solved here
with `gearcore.simulate` (the solver called directly, not the server's answer), and the
Pearson readout is that run's, computed here with numpy.  No answer of the drag's way
is left on screen.
"""

import re

import numpy as np
import pytest

import gearcore
from app.controls import LogSlider
from gearcore import GearboxParams

pytestmark = pytest.mark.browser

LO, HI = GearboxParams.param["C_s"].bounds
XR = "gc.doc().get_model_by_name('x_range')"

DRAG = """([u0, u1, ms]) => new Promise(resolve => {
  const m = gc.widget('gc-w-C_s')
  const t0 = performance.now()
  const frame = () => {
    const f = Math.min((performance.now() - t0) / ms, 1)
    // there and back, ending at u1: every frame a new position
    const u = f < 0.5 ? u0 + (u1 - u0) * 2 * f * 1.3 : u1 + (u0 - u1) * 0.3 * (2 - 2 * f)
    m.value = Math.min(Math.max(Math.round(u * 1000) / 1000, m.start), m.end)
    if (f < 1) { requestAnimationFrame(frame); return }
    m.value = u1
    m.value_throttled = u1
    resolve(m.value)
  }
  requestAnimationFrame(frame)
})"""


def _quiet(pg, timeout_ms=90_000):
    """Wait until no solve is pending and the readouts have followed the last answer."""
    waited = 0
    while waited < timeout_ms:
        if pg.js("gc.ready()") and "ready" in pg.text("gc-busy"):
            before = pg.fingerprint("Kd")
            pg.page.wait_for_timeout(1500)  # past the readouts' pause (REST_DEBOUNCE_MS)
            if pg.fingerprint("Kd") == before and "ready" in pg.text("gc-busy"):
                return
        pg.page.wait_for_timeout(250)
        waited += 250
    raise AssertionError("the page did not become quiet")


@pytest.mark.parametrize("u_end", [2.2, 0.9])
def test_fast_drag_ends_on_the_last_values_run(open_page, u_end):
    pg = open_page()
    u_start = pg.js("gc.widget('gc-w-C_s').value")
    final_u = pg.page.evaluate(DRAG, [u_start, u_end, 1500])
    _quiet(pg)
    c_s = LogSlider.to_value(final_u, LO, HI)
    shown = float(pg.page.locator(".gc-w-C_s .bk-slider-value").first.inner_text().replace(",", ""))
    assert shown == pytest.approx(c_s, rel=1e-3)
    # the truth: the last value's run, solved here
    run = gearcore.simulate({"C_s": c_s}, "steady")
    t_ms = np.asarray(run.signals["t"]) * 1e3
    data = pg.js("(() => { const d = gc.src('lines').data; return {x: Array.from(d.x), "
                 "Kd: Array.from(d.Kd), Da: Array.from(d.Da), Dv: Array.from(d.Dv), "
                 "Ad: Array.from(d.Ad)} })()")
    x = np.array(data["x"])
    k = np.searchsorted(t_ms, x[0] - 1e-9)
    np.testing.assert_allclose(t_ms[k:k + len(x)], x, rtol=0, atol=1e-9)
    for name in ("Kd", "Da", "Dv", "Ad"):
        want = np.asarray(run.signals[name][k:k + len(x)], dtype=np.float32)
        np.testing.assert_array_equal(np.array(data[name], dtype=np.float32), want, err_msg=name)
    # the readout is that run's: r(K_d, Δa) over the window shown
    w0, w1 = pg.js(f"[{XR}.start, {XR}.end]")
    inside = (t_ms >= w0) & (t_ms <= w1)
    r = np.corrcoef(run.signals["Kd"][inside], run.signals["Da"][inside])[0, 1]
    text = pg.text("gc-readout")
    got = float(re.search(r"r\(K_d, Δa\) = ([+-]?\d\.\d+)", text).group(1))
    assert got == pytest.approx(r, abs=2e-3)

