"""Take the dashboard's screenshots (README and docs/dashboard.md).

Starts ``panel serve app`` on a free port and drives Debian's Chromium with
Playwright:

- ``dashboard.png`` (1600x1000, README's picture too): the default gearbox pinned as
  the reference (orange), then a cracked tooth (blue); one pinion revolution shown,
  with the hover readout of the Δv panel;
- ``dashboard_1280.png`` (1280x800, a laptop): the same runs in the compare tab, K_d
  over Δa as z-scores with their Pearson r, and the difference current minus pinned;
- ``dashboard_390.png`` (390x844, a phone): the first view, controls folded away.

Usage, from the project root: ``python -m scripts.screenshot [--out-dir assets]``.
"""

import argparse
from pathlib import Path

from benchmarks import ui_latency as U  # the benchmark's server and browser helpers

ROOT = Path(__file__).resolve().parents[1]

DOC = "Bokeh.documents[0]"
READY = (f"window.Bokeh && Bokeh.documents.length && {DOC}.get_model_by_name('lines') && "
         f"{DOC}.get_model_by_name('lines').data.Kd.length > 0")


def _open(browser, url, width, height, **kw):
    page = browser.new_page(viewport={"width": width, "height": height}, **kw)
    page.add_init_script(U.JS)
    page.goto(url)
    page.wait_for_function(READY, timeout=120_000)
    return page


def _pinned_and_cracked(page):
    page.locator(".gc-pin button").first.click()
    page.wait_for_function(f"{DOC}.get_model_by_name('refs').data.x.length > 0")
    kd_sum = f"{DOC}.get_model_by_name('lines').data.Kd.reduce((s, v, i) => s + v * (1 + i % 7), 0)"
    before = page.evaluate(f"() => {kd_sum}")
    page.locator(".gc-fault-kind select").select_option(label="cracked (reduced stiffness)")
    page.wait_for_function(f"(b) => {kd_sum} !== b", arg=before, timeout=60_000)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out-dir", default=str(ROOT / "assets"))
    args = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright

    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    log = open(out / "screenshot.log", "w")
    proc, url = U.serve("app", U.free_port(), log)
    written = []
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=U.CHROMIUM, args=U.ARGS)

            page = _open(browser, url, 1600, 1000)
            _pinned_and_cracked(page)
            page.locator(".gc-win-rev button").first.click()
            page.wait_for_timeout(1500)  # the readouts follow
            box = page.locator(".bk-Canvas").nth(3).bounding_box()  # the Δv panel
            page.mouse.move(box["x"] + box["width"] * 0.45, box["y"] + box["height"] * 0.5)
            page.wait_for_timeout(500)
            page.screenshot(path=out / "dashboard.png")
            written.append(out / "dashboard.png")
            page.close()

            page = _open(browser, url, 1280, 800)
            _pinned_and_cracked(page)
            page.get_by_text("Compare (overlay)", exact=True).first.click()
            page.wait_for_function(f"() => {{ const s = {DOC}.get_model_by_name('compare-diff');"
                                   " return s && s.data.y.length > 0 }", timeout=60_000)
            page.wait_for_timeout(1000)
            page.locator(".gc-cmp-win-rev button").first.click()  # the cracked tooth in view
            page.wait_for_function(f"() => {{ const x = {DOC}.get_model_by_name('compare').data.x;"
                                   " return x[x.length - 1] > 200 }", timeout=30_000)
            page.wait_for_timeout(1000)
            page.screenshot(path=out / "dashboard_1280.png")
            written.append(out / "dashboard_1280.png")
            page.close()

            page = _open(browser, url, 390, 844, is_mobile=True, has_touch=True,
                         device_scale_factor=1)
            page.wait_for_function("!document.getElementById('sidebar').classList.contains('show')",
                                   timeout=10_000)
            page.wait_for_timeout(1500)
            page.screenshot(path=out / "dashboard_390.png")
            written.append(out / "dashboard_390.png")
            browser.close()
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=30)
        except U.subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.close()
        Path(log.name).unlink(missing_ok=True)
    for path in written:
        print(path)


if __name__ == "__main__":
    main()
