"""Take docs/diagnostics.md's screenshots of the Diagnostics tab's analyst views.

Starts ``panel serve app`` on a free port and drives Debian's Chromium with
Playwright: preset fig16 (a broken pinion tooth), the Diagnostics tab, then each
inner tab (indicators, spectrum with sideband cursors, envelope and cepstrum,
run-up, and the healthy gear's run-up), one PNG each in docs/img/ at 1600x1000
(and the spectrum at 1280x800).

Usage, from the project root: ``python -m scripts.screenshot_analysis [--out-dir docs/img]``.
"""

import argparse
import re
from pathlib import Path

from benchmarks import ui_latency as U  # the benchmark's server and browser helpers

ROOT = Path(__file__).resolve().parents[1]
DOC = "Bokeh.documents[0]"


def has_data(name, key="image"):
    return (f"(() => {{ const s = {DOC}.get_model_by_name('{name}'); "
            f"return s && s.data['{key}'] && s.data['{key}'].length > 0 }})()")


def tab_header(page, name):
    """The header of the tab called `name` (Bokeh's tabs are divs in shadow roots)."""
    return page.locator(".bk-tab").filter(has_text=re.compile(f"^{re.escape(name)}$")).first


def shoot(page, tab, wait, path):
    tab_header(page, tab).click()
    page.wait_for_function(wait, timeout=120_000)
    page.wait_for_timeout(1200)
    page.locator(".gc-diag-tabs").first.scroll_into_view_if_needed()
    page.screenshot(path=str(path), full_page=True)
    print(path)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out-dir", default=str(ROOT / "docs" / "img"))
    args = ap.parse_args(argv)
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    from playwright.sync_api import sync_playwright

    with open(out / "screenshot.log", "w") as log:
        proc, url = U.serve("app", U.free_port(), log)
        try:
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=U.CHROMIUM, args=U.ARGS)
                for w, h in ((1600, 1000), (1280, 800)):
                    page = browser.new_page(viewport={"width": w, "height": h})
                    page.goto(url)
                    page.wait_for_function(f"window.Bokeh && Bokeh.documents.length && "
                                           f"{DOC}.get_model_by_name('lines') && "
                                           f"{DOC}.get_model_by_name('lines').data.Kd.length > 0",
                                           timeout=120_000)
                    page.locator(".gc-preset select").select_option("fig16")
                    page.wait_for_timeout(1500)
                    page.get_by_text("Diagnostics", exact=True).first.click()
                    page.wait_for_function(has_data("diag-indicators", "value"), timeout=120_000)
                    tag = f"{w}x{h}"
                    if w == 1600:
                        shoot(page, "Average and indicators", has_data("diag-indicators", "value"),
                              out / f"diag-indicators-{tag}.png")
                    tab_header(page, "Spectrum").click()
                    page.wait_for_function(has_data("an-spectrum", "x"), timeout=60_000)
                    shoot(page, "Spectrum", has_data("an-cursor-table", "cursor"),
                          out / f"diag-spectrum-{tag}.png")
                    if w == 1600:
                        shoot(page, "Envelope and cepstrum", has_data("an-cepstrum", "rev"),
                              out / f"diag-envelope-cepstrum-{tag}.png")
                        shoot(page, "Run-up", has_data("an-spectrogram"), out / f"diag-runup-{tag}.png")
                        # the healthy gear's run-up: the mesh harmonics through the mesh mode
                        before = page.evaluate(f"() => {DOC}.get_model_by_name('an-spectrogram').data.image")
                        page.locator(".gc-preset select").select_option("default")
                        page.wait_for_function(f"(b) => {DOC}.get_model_by_name('an-spectrogram').data.image "
                                               "!== b", arg=before, timeout=120_000)
                        shoot(page, "Run-up", has_data("an-spectrogram"), out / f"diag-runup-healthy-{tag}.png")
                    page.close()
                browser.close()
        finally:
            proc.terminate()
            proc.wait(timeout=15)
    (out / "screenshot.log").unlink(missing_ok=True)


if __name__ == "__main__":
    main()
