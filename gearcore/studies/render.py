"""Still images of the paper's figures: each figure preset's panels as one PNG.

    gearcore render --preset fig15 --out fig15.png
    gearcore render --all --out-dir assets/gallery

Every signal panel is drawn by the dashboard's own plotting code
(`gearcore.plotting.frames.frame` and `gearcore.plotting.panels.PanelSet`), so the gallery
and the dashboard always show the same thing: same lines, units, tooth-pair
boundaries and T / T_n scale bars.  Two kinds of panel the dashboard has no
plot for are drawn here in the same style: the tooth error function
(``"Er"``, the paper's error-function panels) and the peak-K_d sweep of Fig. 5.
``--all`` also draws the figures of `EXTRA_FIGURES`, beyond the paper: the likeness
of Δa and Δv to K_d against the coupling damping C_s (``coupling_damping.png``).

A panel's ``window`` is in absolute mesh periods t/T (``window_unit`` "T") or
in seconds from the start of the run ("s", drawn in ms).  A preset with a
``reference`` (the healthy gear behind a faulty one, the error-free gear
behind Fig. 11) has that run, with the first run's constant A, drawn in grey.

bokeh, selenium and Chromium with chromedriver are needed (the ``app``
extra); ``import gearcore`` does not import this module.
"""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np
from bokeh.layouts import column
from bokeh.models import Div, FixedTicker, Label, Legend, LegendItem, Range1d, Span
from bokeh.plotting import figure

from ..model.figures import FIGURE_PRESETS
from ..model.mesh import tooth_error
from ..model.params import PRESETS, preset
from ..model.simulate import pack, simulate
from ..plotting.export import chromium_webdriver, save_png
from ..plotting.frames import LINE_COLOR, PANELS, REF_COLOR, X_UNITS, caption_text, frame, x_scale
from ..plotting.panels import PanelSet
from .paper import coupling_damping_likeness, peak_sweep

__all__ = ["preset_layout", "render_preset", "render_all", "panel_runs", "error_function_um",
           "DEFAULT_WIDTH", "PANEL_HEIGHT", "EXTRA_FIGURES", "coupling_damping_figure",
           "coupling_damping_layout"]

#: Width of a rendered figure. [px]
DEFAULT_WIDTH = 1100
#: Height of one panel. [px]
PANEL_HEIGHT = 185

_SWEEP_COLORS = ("#1f4e9c", "#c0392b", "#1e8449")


def _figure_entry(name):
    if name not in FIGURE_PRESETS:
        known = ", ".join(FIGURE_PRESETS)
        if name in PRESETS:
            raise ValueError(f"Preset '{name}' is not one of the paper's figures; "
                             f"allowed: {known}.")
        raise ValueError(f"Unknown preset '{name}'; allowed: {known}.")
    return FIGURE_PRESETS[name]


def _mapping(result):
    return {"signals": result.signals, "meta": result.meta, "params": result.params.to_dict()}


def panel_runs(name):
    """The runs a figure preset draws: a list of (label, params changes, Result, reference).

    One entry per variant (fig12) or a single entry; ``reference`` is the
    preset's ``reference`` run (same A as the first run), else None.
    """

    entry = _figure_entry(name)
    variants = entry.get("variants") or [{"label": None, "params": {}, "panels": entry["panels"]}]
    out = []
    for v in variants:
        p = preset(name, **v["params"])
        result = simulate(p, entry["scenario"])
        ref = None
        if entry.get("reference"):
            changes = dict(entry["reference"]["params"], A=result.meta["A"])
            ref = simulate(p.copy(**changes), entry["scenario"])
        out.append((v["label"], v["params"], result, ref, v["panels"]))
    return out


def error_function_um(result):
    """The tooth error E_r at every sample (the error of the pair in mesh, pits included). [um]"""

    _, e, _, pits = pack(result.params, result.meta.get("scenario", "steady"))
    a_e = result.params.a_e
    tau = np.asarray(result.tau, dtype=float)
    tooth = np.asarray(result.tooth, dtype=np.int64)
    return np.array([tooth_error(t, int(i), e, a_e, pits) for t, i in zip(tau, tooth)]) * 1e6


def _x_unit_and_window(entry, panel):
    unit = panel.get("window_unit")
    window = panel.get("window")
    if window is None:
        return ("T" if entry["scenario"] == "steady" else "ms"), None
    if unit == "T":
        return "T", (float(window[0]), float(window[1]))
    if unit == "s":
        return "ms", (float(window[0]) * 1e3, float(window[1]) * 1e3)
    raise ValueError(f"Panel window_unit = {unit!r}; allowed: 'T' or 's'.")


def _select(result, panel):
    return result.select(period=panel["period"]) if panel.get("period") else result


def _signal_figure(entry, panel, result, ref, width, height):
    """One signal panel drawn by the dashboard's PanelSet (the other four are discarded)."""

    x_unit, window = _x_unit_and_window(entry, panel)
    run = _mapping(_select(result, panel))
    reference = _mapping(_select(ref, panel)) if ref is not None else None
    ps = PanelSet(width=width, panel_height=height, overview=False, interactive=False)
    ps.apply(frame(run, x_unit, window, reference, n_out=2 * width))
    fig = ps.figures[panel["signal"]]
    sym, unit, meaning = {n: (s, u, m) for n, s, u, m in PANELS}[panel["signal"]]
    fig.title.text = f"{panel['label']}: {meaning}"
    fig.xaxis.axis_label = X_UNITS[x_unit]
    if fig.legend:
        items = fig.legend[0].items
        if reference is None:
            fig.legend[0].visible = False
        else:
            items[1].label = {"value": entry["reference"]["label"]}
            items[0].label = {"value": "this run"}
    return fig


def _error_figure(entry, panel, result, ref, width, height):
    """The tooth error function of the samples shown (paper's error-function panels)."""

    x_unit, window = _x_unit_and_window(entry, panel)
    sel = _select(result, panel)
    x = np.asarray(sel.t) * x_scale(sel.meta, x_unit)
    er = error_function_um(sel)
    lo, hi = (x[0], x[-1]) if window is None else window
    m = (x >= lo) & (x <= hi)
    fig = figure(width=width, height=height, tools="", toolbar_location=None,
                 x_range=Range1d(lo, hi), min_border_left=70, output_backend="canvas",
                 title=f"{panel['label']}: tooth error E_r of the pair in mesh")
    fig.title.text_font_size = "11px"
    if ref is not None:
        rs = _select(ref, panel)
        rx = np.asarray(rs.t) * x_scale(rs.meta, x_unit)
        rm = (rx >= lo) & (rx <= hi)
        fig.line(rx[rm], error_function_um(rs)[rm], color=REF_COLOR, line_width=1.6, alpha=0.9)
    fig.line(x[m], er[m], color=LINE_COLOR, line_width=1.2)
    vals = er[m]
    span = float(np.ptp(vals)) or 1.0
    fig.y_range = Range1d(float(vals.min()) - 0.08 * span, float(vals.max()) + 0.12 * span)
    fig.yaxis.axis_label = "E_r [µm]"
    fig.xaxis.axis_label = X_UNITS[x_unit]
    fig.xaxis.axis_label_text_font_size = "11px"
    fig.yaxis.axis_label_text_font_size = "11px"
    return fig


def _sweep_figure(name, width, height):
    """Fig. 5: the largest K_d of a steady run against the tooth error, per error mode."""

    entry = _figure_entry(name)
    sw = entry["sweep"]
    fig = figure(width=width, height=2 * height, tools="", toolbar_location=None,
                 min_border_left=70, output_backend="canvas",
                 title="Largest K_d of a steady run (one pinion revolution) against the "
                       "tooth error e, for three error modes (a; e; r)")
    fig.title.text_font_size = "11px"
    items = []
    for color, (label, (vals, peaks)) in zip(_SWEEP_COLORS, peak_sweep(name).items()):
        ln = fig.line(vals, peaks, color=color, line_width=1.6)
        dots = fig.scatter(vals, peaks, color=color, size=6)
        items.append(LegendItem(label=label, renderers=[ln, dots]))
    fig.add_layout(Legend(items=items, location="top_left", label_text_font_size="11px"))
    fig.xaxis.axis_label = f"tooth error e [{sw['unit']}]"
    fig.yaxis.axis_label = "max K_d [-]"
    return fig


#: Where C_s = 0 is drawn on the log axis of the likeness figure [N m s/rad] (labelled "0").
ZERO_AT = 1.0


def coupling_damping_figure(curve, width=DEFAULT_WIDTH, height=2 * PANEL_HEIGHT, title=None):
    """r(K_d, Δa) and r(K_d, Δv) against C_s on a log axis, C_s = 0 shown (at `ZERO_AT`).

    `curve`: `gearcore.studies.paper.coupling_damping_likeness` (or a mapping with the same keys).
    The least likeness is marked (solid) beside its estimate from the pinion's damping
    impedance at the mesh mode, 2 pi f_n I_1p (dashed).
    """

    cs = np.asarray(curve["C_s"], dtype=float)
    x = np.where(cs > 0, cs, ZERO_AT)
    fig = figure(width=width, height=height, x_axis_type="log", tools="", toolbar_location=None,
                 min_border_left=70, output_backend="canvas",
                 x_range=Range1d(0.7 * ZERO_AT, 1.5 * max(float(x.max()), 10 * ZERO_AT)),
                 y_range=Range1d(0.0, 1.05),
                 title=title or "Likeness of Δa and Δv to K_d against the coupling damping C_s "
                                "(steady run, |Pearson r| over the record)")
    fig.title.text_font_size = "11px"
    items = []
    for key, label, color in (("r_Kd_Da", "|r(K_d, Δa)|", _SWEEP_COLORS[0]),
                              ("r_Kd_Dv", "|r(K_d, Δv)|", _SWEEP_COLORS[1])):
        y = np.asarray(curve[key], dtype=float)
        ln = fig.line(x[cs > 0], y[cs > 0], color=color, line_width=1.6)
        dots = fig.scatter(x, y, color=color, size=6)
        items.append(LegendItem(label=label, renderers=[ln, dots]))
    decades = [10.0 ** k for k in range(1, int(np.ceil(np.log10(x.max()))) + 1)]
    fig.xaxis.ticker = FixedTicker(ticks=[ZERO_AT] + decades)
    fig.xaxis.major_label_overrides = {ZERO_AT: "0"}
    least, est = float(curve["least"]), float(curve["estimate"])
    fig.add_layout(Span(location=least, dimension="height", line_color="#333", line_width=1.5))
    fig.add_layout(Span(location=est, dimension="height", line_color="#333", line_width=1.5,
                        line_dash="dashed"))
    fig.add_layout(Label(x=least, y=0.06, text=f" least likeness C_s = {least:.0f}",
                         text_font_size="10px", x_offset=3))
    fig.add_layout(Label(x=est, y=0.14, text=f"2π f_n I_1p = {est:.0f} ", text_font_size="10px",
                         text_align="right", x_offset=-3))
    fig.add_layout(Legend(items=items, location="bottom_left", label_text_font_size="11px"))
    fig.xaxis.axis_label = "coupling damping C_s [N m s/rad] (log axis; 0 drawn left of 10)"
    fig.yaxis.axis_label = "|Pearson r| [-]"
    return fig


#: Figures of `gearcore render` beyond the paper's presets: name -> (doc, layout builder).
EXTRA_FIGURES = {
    "coupling_damping": "r(K_d, Δa) and r(K_d, Δv) against the coupling damping C_s, 0 to 1e5",
}


def coupling_damping_layout(width=DEFAULT_WIDTH, panel_height=PANEL_HEIGHT):
    """The likeness figure with its caption (gearcore render's ``coupling_damping``)."""

    curve = coupling_damping_likeness()
    text = (f"<div style='font: 13px sans-serif; width: {width - 20}px'><b>Beyond the paper: "
            "how alike Δa and Δv are to K_d as the coupling damping C_s grows</b><br>"
            "<span style='font-size: 11px'>Default drive (docs/model.md 13), steady run, one run "
            f"per C_s. Least likeness at C_s = {curve['least']:.0f} N m s/rad; the pinion's "
            f"damping impedance at the mesh mode 2π f_n I_1p = {curve['estimate']:.0f} "
            "N m s/rad.</span></div>")
    return column(Div(text=text, width=width),
                  coupling_damping_figure(curve, width, 2 * panel_height), width=width)


def _header(name, entry, runs, width):
    _, _, first, _, _ = runs[0]
    head, body = caption_text(first.meta, first.params.to_dict(), entry["scenario"])
    extra = ""
    if len(runs) > 1:
        extra = " Variants, top to bottom: " + ", ".join(html.escape(r[0]) for r in runs) + "."
    title = (f"{html.escape(entry['figure'])} (preset {html.escape(name)}): "
             f"{html.escape(entry['caption'])}")
    return (f"<div style='font: 13px sans-serif; width: {width - 20}px'><b>{title}</b>"
            f"{html.escape(extra)}<br><span style='font-size: 11px'>{html.escape(head)}</span><br>"
            f"<span style='font-size: 10px; color: #555'>{html.escape(body)}</span></div>")


def preset_layout(name, width=DEFAULT_WIDTH, panel_height=PANEL_HEIGHT):
    """The Bokeh layout of a figure preset: a caption above its panels, top to bottom."""

    if name in EXTRA_FIGURES:
        return coupling_damping_layout(width, panel_height)
    entry = _figure_entry(name)
    runs = panel_runs(name)
    figs = []
    if "sweep" in entry:
        figs.append(_sweep_figure(name, width, panel_height))
    else:
        for _label, _params, result, ref, panels in runs:
            for panel in panels:
                if panel["signal"] == "Er":
                    figs.append(_error_figure(entry, panel, result, ref, width, panel_height))
                else:
                    figs.append(_signal_figure(entry, panel, result, ref, width, panel_height))
    div = Div(text=_header(name, entry, runs, width), width=width)
    return column(div, *figs, width=width)


def render_preset(name, path, *, width=DEFAULT_WIDTH, webdriver=None, timeout=60):
    """Write the figure preset `name` as a PNG file; returns the path.

    Parameters
    ----------
    name : str
        A key of `gearcore.model.figures.FIGURE_PRESETS`.
    path : str or path-like
        Where to write the PNG.
    webdriver : selenium WebDriver, optional
        A driver to reuse; a headless Chromium is started (and stopped) if omitted.
    """

    return Path(save_png(preset_layout(name, width=width), path, webdriver, timeout))


def render_all(out_dir, names=None, *, width=DEFAULT_WIDTH, progress=None):
    """Write every figure preset (or `names`) as ``out_dir/<name>.png`` with one browser.

    Returns the list of paths written.
    """

    names = list(FIGURE_PRESETS) + list(EXTRA_FIGURES) if names is None else list(names)
    for n in names:
        if n not in EXTRA_FIGURES:
            _figure_entry(n)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    driver = chromium_webdriver()
    written = []
    try:
        for n in names:
            path = render_preset(n, out_dir / f"{n}.png", width=width, webdriver=driver)
            written.append(path)
            if progress is not None:
                progress(n, path)
    finally:
        driver.quit()
    return written


def _png_size(path):
    """(width, height) of a PNG file from its header, or None if it is not a PNG."""
    with open(path, "rb") as fh:
        head = fh.read(24)
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        return None
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")

