"""Take README's screenshot of the dashboard (assets/dashboard.png).

Starts ``panel serve app`` on a free port and drives Debian's Chromium with
Playwright: the default gearbox, pinned as the reference (grey), then a cracked
tooth (blue); zoomed to 190-262 ms, with the hover readout of the Δv panel shown.

Usage: ``python scripts/screenshot.py [--out assets/dashboard.png]``.
"""

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

import ui_latency as U  # noqa: E402  (the benchmark's server and browser helpers)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(ROOT / "assets" / "dashboard.png"))
    args = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright

    log = open(Path(args.out).with_suffix(".log"), "w")
    proc, url = U.serve("app", U.free_port(), log)
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=U.CHROMIUM, args=U.ARGS)
            page = browser.new_page(viewport={"width": 1600, "height": 1000})
            page.add_init_script(U.JS)
            page.goto(url)
            doc = "Bokeh.documents[0]"
            page.wait_for_function(f"window.Bokeh && Bokeh.documents.length && "
                                   f"{doc}.get_model_by_name('lines').data.Kd.length > 0",
                                   timeout=120_000)
            page.locator(".gc-pin button").first.click()
            page.wait_for_function(f"{doc}.get_model_by_name('refs').data.x.length > 0")
            before = page.evaluate(f"() => {doc}.get_model_by_name('lines').data.Kd")
            page.locator(".gc-fault-kind select").select_option(label="cracked (reduced stiffness)")
            page.wait_for_function(f"(b) => {doc}.get_model_by_name('lines').data.Kd !== b",
                                   arg=before, timeout=60_000)
            page.evaluate(f"() => {{ const r = {doc}.get_model_by_name('x_range');"
                          " r.setv({start: 190, end: 262}) }")
            page.wait_for_timeout(1500)  # the refined window and the readouts
            box = page.locator(".bk-Canvas").nth(2).bounding_box()  # the Δv panel
            page.mouse.move(box["x"] + box["width"] * 0.45, box["y"] + box["height"] * 0.5)
            page.wait_for_timeout(500)
            page.screenshot(path=args.out)
            browser.close()
    finally:
        proc.terminate()
        proc.wait(timeout=15)
        log.close()
        Path(log.name).unlink(missing_ok=True)
    print(args.out)


if __name__ == "__main__":
    main()
