"""A still image of the five panels: the dashboard's PNG export and ``gearcore render``.

`render_png` draws a run with the dashboard's own `PanelSet` under a caption of its
parameters and writes it through headless Chromium (selenium and chromedriver).
"""

from __future__ import annotations

import os
import shutil

from bokeh.io import export_png
from bokeh.layouts import column
from bokeh.models import Div

from .frames import caption_text, frame
from .panels import PanelSet

__all__ = ["render_layout", "render_png", "save_png", "chromium_webdriver"]


def render_layout(run, x_unit="ms", window=None, reference=None, width=1400, panel_height=170):
    """A still layout: a caption of the parameters above the five panels."""
    ps = PanelSet(width=width, panel_height=panel_height, overview=False, interactive=False)
    ps.apply(frame(run, x_unit, window, reference, n_out=2 * width))
    head, body = caption_text(run["meta"], run["params"], run["meta"].get("scenario"))
    div = Div(text=f"<div style='font: 12px sans-serif; width: {width - 20}px'><b>{head}</b><br>"
                   f"<span style='font-size: 10.5px'>{body}</span></div>", width=width)
    return column(div, ps.grid, width=width)


def chromium_webdriver():
    """A headless Chromium driven by selenium and chromedriver (Debian's by default).

    The browser and driver are taken from ``$GEARCORE_CHROMIUM`` and
    ``$GEARCORE_CHROMEDRIVER`` or found on ``PATH`` as chromium / chromedriver.
    """

    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    binary = os.environ.get("GEARCORE_CHROMIUM") or shutil.which("chromium") or shutil.which(
        "chromium-browser") or shutil.which("google-chrome")
    driver = os.environ.get("GEARCORE_CHROMEDRIVER") or shutil.which("chromedriver")
    if not binary or not driver:
        raise RuntimeError("PNG export needs Chromium and chromedriver (Debian: apt-get install "
                           "chromium chromium-driver).")
    opts = webdriver.ChromeOptions()
    opts.binary_location = binary
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--disable-background-networking", "--disable-component-update", "--no-first-run",
                "--hide-scrollbars", "--force-device-scale-factor=1", "--window-size=1600,1400"):
        opts.add_argument(arg)
    return webdriver.Chrome(service=Service(executable_path=driver), options=opts)


def render_png(run, path, x_unit="ms", window=None, reference=None, width=1400, webdriver=None,
               timeout=30):
    """Save the five panels with a caption of the parameters as one PNG file.

    Parameters
    ----------
    run : mapping
        ``{"signals", "meta", "params"}`` (``params`` as ``GearboxParams.to_dict()``).
    path : str or path-like
        Where to write the PNG.
    webdriver : selenium WebDriver, optional
        A driver to reuse; a headless Chromium is started (and stopped) if omitted.
    """
    return save_png(render_layout(run, x_unit, window, reference, width), path, webdriver, timeout)


def save_png(layout, path, webdriver=None, timeout=30):
    """Write a Bokeh layout as a PNG through headless Chromium; returns the path.

    ``webdriver``: a selenium WebDriver to reuse; one is started (and stopped) if omitted.
    """

    own = webdriver is None
    driver = chromium_webdriver() if own else webdriver
    try:
        export_png(layout, filename=str(path), webdriver=driver, timeout=timeout)
    finally:
        if own:
            driver.quit()
    return path
