"""Bokeh figures of the five outputs of docs/model.md section 11: K_d, Δa, Δv, K_d1 and A_d.

`PanelSet` owns the five linked panels (and the overview strip), built once, for the
dashboard (``app/plots_view.py``) and for a still image (`gearcore.plotting.export`),
so both always draw the same thing.  `PanelSet.apply` draws a frame of
`gearcore.plotting.frames`: it only replaces ``ColumnDataSource.data`` and range ends;
figures are never rebuilt.  `CompareSet` draws the compare view's frame.

bokeh is an optional dependency of gearcore: only `gearcore.plotting.panels` and
`gearcore.plotting.export` import it, and ``import gearcore`` imports neither.
"""

from __future__ import annotations

import numpy as np
from bokeh.core.properties import value
from bokeh.layouts import column, gridplot
from bokeh.models import (AllIndices, AllLabels, BasicTicker, BasicTickFormatter,
                          BoxInteractionHandles, BoxZoomTool, ColumnDataSource, CustomJS,
                          GlyphRenderer, Grid, HoverTool, LabelSet, Legend, LegendItem, Line,
                          LinearAxis, LinearScale, PanTool, Plot, Range1d, RangeTool, ResetTool,
                          SaveTool, Segment, UnionRenderers, VSpan, WheelZoomTool)
from bokeh.models.annotations.geometry import AreaVisuals
from bokeh.plotting import figure

from .frames import (COMPARE_COLOR, LINE_COLOR, PANELS, REF_COLOR, SCALE_BAR_PANELS, TOOTH_COLOR,
                     X_UNITS)

__all__ = ["PanelSet", "CompareSet"]


class _Shared:
    """The Bokeh models without a view in the browser that the plots of one `PanelSet`
    share, and the plots built with them (instead of `bokeh.plotting.figure`, which
    gives each plot its own of every one).

    Bokeh builds a model's default of such a property when the model is made, also
    when a value is given for it (it compares the two), so a shared model is put in
    place of a default only where that saves models sent; a model's own defaults
    (a plot's toolbar, a renderer's view, a zoom tool's box) are kept and changed
    rather than replaced by new ones, which would be built beside them.
    """

    def __init__(self):
        self.scale = LinearScale()  # (each plot's frame clones it)
        self.x_ticker, self.y_ticker = BasicTicker(), BasicTicker()
        self.formatter = BasicTickFormatter()
        self.label_policy = AllLabels()
        self.filter = AllIndices()
        self.policy = UnionRenderers()
        # (Bokeh's own look; the zoom boxes are not editable, so they never show them)
        self.handles = BoxInteractionHandles(all=AreaVisuals(
            fill_color="white", fill_alpha=1.0, line_color="black", line_alpha=1.0,
            hover_fill_color="lightgray", hover_fill_alpha=1.0))

    def axis(self, ticker, **look):
        return LinearAxis(ticker=ticker, formatter=self.formatter,
                          major_label_policy=self.label_policy, axis_label_text_font_size="11px",
                          **look)

    def plot(self, *, x_axis, tools, title=None, y_ticker=None, y_label_style="italic", **kw):
        """A Plot with a y axis, an x axis if `x_axis`, both grids and `tools`."""
        tools = list(tools)
        fig = Plot(x_scale=self.scale, y_scale=self.scale,
                   toolbar_location="right" if tools else None, **kw)
        if title:
            fig.title.update(text=title, text_font_size="11px")
        else:
            fig.title = None
        fig.toolbar.update(tools=tools, logo=None)
        y_ticker = y_ticker or self.y_ticker
        fig.add_layout(self.axis(y_ticker, axis_label_text_font_style=y_label_style), "left")
        if x_axis:
            fig.add_layout(self.axis(self.x_ticker, axis_label=X_UNITS["ms"]), "below")
        fig.add_layout(Grid(dimension=0, ticker=self.x_ticker), "center")
        fig.add_layout(Grid(dimension=1, ticker=y_ticker), "center")
        return fig

    def panel_tools(self):
        """x pan, x wheel zoom (on from the start), x box zoom, box zoom, y wheel zoom,
        reset and save."""
        def box(**kw):
            tool = BoxZoomTool(**kw)
            tool.overlay.handles = self.handles
            return tool
        return [PanTool(dimensions="width"), WheelZoomTool(dimensions="width"),
                box(dimensions="width"), box(dimensions="both"), WheelZoomTool(dimensions="height"),
                ResetTool(), SaveTool()]

    def glyph(self, fig, source, glyph, **kw):
        """`fig.add_glyph`, the renderer's view with the shared filter."""
        r = GlyphRenderer(data_source=source, glyph=glyph, **kw)
        r.view.filter = self.filter
        fig.renderers.append(r)
        return r


class PanelSet:
    """The five linked panels (and an optional overview strip), built once.

    Parameters
    ----------
    width : int, optional
        Fixed width in pixels; stretch to the container if omitted.
    panel_height : int
        Height of each of the five panels. [px]
    overview : bool
        Add the overview strip with a range tool that picks the zoom window.
    interactive : bool
        Tools and hover (off for still images).
    """

    def __init__(self, width=None, panel_height=150, overview=True, interactive=True):
        sizing = {"sizing_mode": "stretch_width"} if width is None else {"width": width}
        self.x_range = Range1d(0.0, 1.0, name="x_range")
        self.sources = {}
        self.figures = {}
        self.hovers = []
        self.teeth = ColumnDataSource({"x": []}, name="teeth")
        self.periods = ColumnDataSource({"x": []}, name="periods")
        self.tooth_labels = ColumnDataSource({"x": [], "y": [], "text": []}, name="tooth-labels")
        # one table for the five lines and one for the reference: the time column is sent once,
        # and while only the values change (a slider drag) only they are sent
        names = [n for n, *_ in PANELS]
        self.lines = ColumnDataSource({k: [] for k in ["x", "t_ms", "tooth", "period", *names]},
                                      name="lines")
        self.refs = ColumnDataSource({k: [] for k in ["x", *names]}, name="refs")
        self._toggled = []  # (renderer, what it shows)
        self._ylabels = {}
        self._ref_item = None  # the legend's entry of the reference (still images only)
        # Every Bokeh model costs the server some 2 ms per page (its properties' defaults,
        # the document's index, sending it), so the panels are assembled from Plot directly
        # and share every model that has no view in the browser: one scale (each plot
        # clones it), one ticker per axis kind, one tick formatter and label policy, one
        # filter of the renderers' views and selection policy of the sources, one look of
        # the zoom boxes' handles.  The four upper panels have no x axis at all (their x
        # grid takes the shared ticker): the time axis is the bottom panel's.
        sh = _Shared()
        for k, (name, sym, unit, meaning) in enumerate(PANELS):
            last = k == len(PANELS) - 1
            # No titles and one shared time axis at the bottom: every text a plot draws is
            # re-styled on each redraw, and that is most of the cost of an update in a browser.
            fig = sh.plot(height=panel_height + (30 if last else 0), x_range=self.x_range,
                          y_range=Range1d(-1, 1), name=f"fig-{name}", output_backend="canvas",
                          min_border_left=70, min_border_top=4, min_border_bottom=4,
                          title=f"{sym}: {meaning}" if not interactive else None,
                          x_axis=last or not interactive, tools=sh.panel_tools() if interactive else (),
                          y_label_style="normal",
                          **sizing)
            fig.yaxis.axis_label = self._ylabels[name] = f"{sym} [{unit}]"
            bars = ColumnDataSource({"x0": [], "x1": [], "y0": [], "y1": [], "color": []},
                                    name=f"{name}-bars")
            labels = ColumnDataSource({"x": [], "y": [], "text": [], "color": []},
                                      name=f"{name}-labels")
            # renderers with nothing to show are hidden: hidden renderers cost no redraw.
            # A glyph's selection and muted looks are left to the browser ("auto"):
            # figure.line and friends build both as models of their own, and every model
            # makes the page dearer to build, send and load.
            r_teeth = sh.glyph(fig, self.teeth, VSpan(x="x", line_color=TOOTH_COLOR, line_alpha=0.7,
                                                      line_width=1, line_dash=[2, 3]), visible=False)
            r_periods = sh.glyph(fig, self.periods, VSpan(x="x", line_color="#555555", line_width=2,
                                                          line_dash="dashed"), visible=False)
            # width 1, opaque: wider or translucent lines are much slower to draw in software
            r_line = sh.glyph(fig, self.lines, Line(x="x", y=name, line_color=LINE_COLOR, line_width=1))
            # the reference over the current run: where both coincide it is the one seen
            r_ref = sh.glyph(fig, self.refs, Line(x="x", y=name, line_color=REF_COLOR, line_width=1),
                             visible=False)
            self._toggled.append((r_teeth, "teeth"))
            self._toggled.append((r_periods, "periods"))
            self._toggled.append((r_ref, "ref"))
            if name in SCALE_BAR_PANELS:
                sh.glyph(fig, bars, Segment(x0="x0", y0="y0", x1="x1", y1="y1",
                                            line_color={"field": "color"}, line_width=3))
                fig.add_layout(LabelSet(x="x", y="y", text="text", source=labels,
                                        text_color="color", text_font_size="10px", y_offset=-6,
                                        x_offset=2))
            if name == "Kd":
                fig.add_layout(LabelSet(x="x", y="y", text="text", source=self.tooth_labels,
                                        text_font_size="9px", text_color="#777777",
                                        text_align="center"))
            if name == "Kd" and not interactive:
                # still images only: Bokeh's legend is made of page elements that it rebuilds
                # on every redraw, which makes each redraw of the page's plots recompute the
                # page's styles; the page says what grey means in the line under its plots
                self._ref_item = LegendItem(label="reference (pinned)", renderers=[r_ref],
                                            visible=False)
                legend = Legend(items=[LegendItem(label="current run", renderers=[r_line]),
                                       self._ref_item],
                                location="top_right", background_fill_alpha=0.6,
                                label_text_font_size="10px", padding=2, spacing=0, margin=4)
                fig.add_layout(legend)
            if interactive:
                hover = HoverTool(renderers=[r_line], mode="vline",
                                  tooltips=self._tooltips(name, sym, unit, "ms"))
                fig.add_tools(hover)
                self.hovers.append((hover, name, sym, unit))
            self.sources[name] = {"bars": bars, "labels": labels}
            self.figures[name] = fig
        figs = [self.figures[name] for name, *_ in PANELS]
        self.overview = None
        self.overview_source = None
        if overview:
            self.overview_source = ColumnDataSource({"x": [], "y": []}, name="overview")
            self.overview_labels = ColumnDataSource({"x": [], "y": [], "text": []},
                                                    name="overview-labels")
            rt = RangeTool(x_range=self.x_range)
            rt.overlay.fill_color = "#1f4e9c"
            rt.overlay.fill_alpha = 0.18
            rt.overlay.line_color = "#1f4e9c"
            rt.overlay.line_width = 2
            ov = sh.plot(height=110, x_range=Range1d(0, 1), y_range=Range1d(-1, 1),
                         name="overview-fig", min_border_left=70,
                         title="Overview of the whole record (K_d): drag or resize the shaded "
                               "window, or click to move it there",
                         x_axis=True, y_ticker=BasicTicker(desired_num_ticks=2), tools=[rt],
                         **sizing)
            ov.yaxis.axis_label = "K_d [-]"
            sh.glyph(ov, self.overview_source, Line(x="x", y="y", line_color=LINE_COLOR, line_width=1))
            sh.glyph(ov, self.periods, VSpan(x="x", line_color="#555555", line_width=2, line_dash="dashed"))
            ov.add_layout(LabelSet(x="x", y="y", text="text", source=self.overview_labels,
                                   text_font_size="10px", text_align="center", text_color="#555555"))
            # a click moves the window there (same width): a window of a few mesh periods
            # in a long record is only a few pixels wide in the strip
            ov.js_on_event("tap", CustomJS(args={"r": self.x_range}, code="""
                const w = r.end - r.start, x = cb_obj.x
                r.setv({start: x - w / 2, end: x + w / 2})"""))
            self.overview = ov
        # The strip is the grid's last row, always shown (the steady record or the full run).
        # Not hidden: a hidden figure keeps the browser's document from ever reporting itself
        # ready; not a layout of its own either: a second plot layout beside the grid inside
        # Panel's Tabs keeps the grid's side panels from ever finishing, with the same effect.
        # the strip first: at a laptop's height it is seen without scrolling
        rows = ([[self.overview]] if overview else []) + [[f] for f in figs]
        # one selection policy for every source (none is selected from: a policy of its own
        # each would be models for nothing)
        plots = figs + ([self.overview] if overview else [])
        sources = {r.data_source for f in plots for r in f.renderers}
        sources |= {a.source for f in plots for a in f.center if isinstance(a, LabelSet)}
        for source in sources:
            source.selection_policy = sh.policy
        self.grid = gridplot(rows, merge_tools=True, toolbar_location="right" if interactive else None,
                             **sizing)
        if interactive:
            # mouse-wheel zoom on x is on from the start: each plot's own toolbar (which
            # takes its events) and the grid's merged one (which shows the choice)
            for fig in figs:
                fig.toolbar.active_scroll = next(t for t in fig.toolbar.tools if isinstance(
                    t, WheelZoomTool) and t.dimensions == "width")
            for tool in self.grid.toolbar.tools:
                inner = getattr(tool, "tools", [tool])
                if inner and isinstance(inner[0], WheelZoomTool) and inner[0].dimensions == "width":
                    self.grid.toolbar.active_scroll = tool
                    break
        self.layout = self.grid
        self._x_unit = "ms"

    @staticmethod
    def _tooltips(name, sym, unit, x_unit):
        tips = [("t", "@t_ms{0.000} ms")]
        if x_unit == "T":
            tips.append(("t/T", "@x{0.000}"))
        u = "" if unit in ("", "-") else f" {unit}"  # dimensionless: no dangling unit
        tips += [(sym, f"@{{{name}}}{{0.0000}}{u}"), ("tooth", "@tooth"), ("period", "@period")]
        return tips

    def set_x_unit(self, x_unit):
        """Change the axis label and hover of the time axis (no data change)."""
        if x_unit == self._x_unit:
            return
        self._x_unit = x_unit
        for fig in self.figures.values():
            fig.xaxis.axis_label = X_UNITS[x_unit]
        if self.overview is not None:
            self.overview.xaxis.axis_label = X_UNITS[x_unit]
        for hover, name, sym, unit in self.hovers:
            hover.tooltips = self._tooltips(name, sym, unit, x_unit)

    def apply(self, fr, *, set_window=True):
        """Show a `frame` on the five panels: replace source data and range ends only.

        The overview strip is updated apart, by `apply_overview`.
        """
        self.set_x_unit(fr["x_unit"])
        _set_columns(self.lines, fr["lines"])
        _set_columns(self.refs, fr["refs"])
        for name, *_ in PANELS:
            s = self.sources[name]
            if name in SCALE_BAR_PANELS:
                _set(s["bars"], fr["bars"][name])
                _set(s["labels"], fr["labels"][name])
            lo, hi = fr["y_ranges"][name]
            fig = self.figures[name]
            fig.y_range.update(start=lo, end=hi)
            label = self._ylabels[name] + (" · y: 1st–99th pct" if name in fr.get("y_clipped", ()) else "")
            if fig.yaxis[0].axis_label != label:
                fig.yaxis.axis_label = label
        has_ref = bool(len(fr["refs"]["x"]))
        if self._ref_item is not None and self._ref_item.visible != has_ref:
            self._ref_item.visible = has_ref
        shown = {"ref": has_ref, "teeth": bool(len(fr["teeth"]["x"])),
                 "periods": bool(len(fr["periods"]["x"]))}
        for renderer, what in self._toggled:
            if renderer.visible != shown[what]:
                renderer.visible = shown[what]
        _set(self.teeth, fr["teeth"])
        _set(self.tooth_labels, fr["tooth_labels"])
        _set(self.periods, fr["periods"])
        if set_window:
            e0, e1 = fr["extent"]
            w0, w1 = fr["window"]
            # (no bounds: bounds of the old unit would clamp the new window on the way)
            self.x_range.update(start=w0, end=w1, reset_start=e0, reset_end=e1)

    def apply_overview(self, fr):
        """Show the overview strip of a `frame` (K_d over the whole run, the period labels)."""
        if self.overview is not None:
            _set_columns(self.overview_source, fr["overview"])
            _set(self.overview_labels, fr["overview_labels"])
            e0, e1 = fr["extent"]
            self.overview.x_range.update(start=e0, end=e1)
            lo, hi = fr["overview_range"]
            self.overview.y_range.update(start=lo, end=hi)


class CompareSet:
    """The compare view: two signals as z-scores on one plot, and current minus pinned.

    ``x_range``: the range to share (the five panels'), so the window is the same.
    `apply` takes a `compare_frame`.
    """

    def __init__(self, x_range, height=260, diff_height=200):
        sizing = {"sizing_mode": "stretch_width"}
        tools = "xpan,xwheel_zoom,xbox_zoom,reset,save"
        self.x_range = x_range
        self.overlay = ColumnDataSource({"x": [], "a": [], "b": []}, name="compare")
        self.diff = ColumnDataSource({"x": [], "y": []}, name="compare-diff")
        self.fig = figure(height=height, x_range=x_range, y_range=Range1d(-3, 3), tools=tools,
                          name="fig-compare", min_border_left=70, output_backend="canvas", **sizing)
        self.fig.yaxis.axis_label = "z-score [-] (mean 0, sd 1 in the window)"
        self.r_a = self.fig.add_glyph(self.overlay, Line(x="x", y="a", line_color=LINE_COLOR, line_width=1))
        self.r_b = self.fig.add_glyph(self.overlay, Line(x="x", y="b", line_color=COMPARE_COLOR,
                                                         line_width=1))
        self.legend = Legend(items=[LegendItem(label="K_d", renderers=[self.r_a]),
                                    LegendItem(label="Δa", renderers=[self.r_b])],
                             location="top_right", background_fill_alpha=0.7,
                             label_text_font_size="11px", padding=2, spacing=0, margin=4)
        self.fig.add_layout(self.legend)
        self.dfig = figure(height=diff_height, x_range=x_range, y_range=Range1d(-1, 1), tools=tools,
                           name="fig-compare-diff", min_border_left=70, output_backend="canvas",
                           **sizing)
        self.dfig.add_glyph(self.diff, Line(x="x", y="y", line_color="#117a65", line_width=1))
        for f in (self.fig, self.dfig):
            f.toolbar.logo = None
            f.toolbar.active_scroll = f.select_one({"type": WheelZoomTool})
            f.xaxis.axis_label = X_UNITS["ms"]
            f.xaxis.axis_label_text_font_size = "11px"
            f.yaxis.axis_label_text_font_size = "11px"
            f.title.text_font_size = "11px"
        self.layout = column(self.fig, self.dfig, **sizing)

    @staticmethod
    def _label_text(item):
        label = item.label
        if isinstance(label, dict):
            return label.get("value")
        return getattr(label, "value", label)

    def apply(self, cf, x_unit):
        sym = {n: sy for n, sy, *_ in PANELS}
        unit = {n: u for n, _, u, *_ in PANELS}
        _set_columns(self.overlay, cf["overlay"])
        _set_columns(self.diff, cf["diff"])
        lo, hi = cf["overlay_range"]
        self.fig.y_range.update(start=lo, end=hi)
        lo, hi = cf["diff_range"]
        self.dfig.y_range.update(start=lo, end=hi)
        a, b, d = cf["a"], cf["b"], cf["diff_of"]
        la, lb = f"{sym[a]} (z-score)", f"{sym[b]} (z-score)"
        if [self._label_text(it) for it in self.legend.items] != [la, lb]:
            self.legend.items[0].label = value(la)  # a text, not a column name
            self.legend.items[1].label = value(lb)
        title = (f"{sym[a]} and {sym[b]} over the window shown, each normalised: "
                 "(y - mean)/standard deviation")
        if self.fig.title.text != title:
            self.fig.title.text = title
        dtitle = (f"Difference current - pinned reference of {sym[d]}" if cf["has_ref"] else
                  f"Difference current - pinned reference of {sym[d]}: pin a reference first "
                  "(Pin as reference)")
        if self.dfig.title.text != dtitle:
            self.dfig.title.text = dtitle
        ylab = f"Δ{sym[d]} [{unit[d]}]" if not sym[d].startswith("Δ") else f"{sym[d]} difference [{unit[d]}]"
        if self.dfig.yaxis[0].axis_label != ylab:
            self.dfig.yaxis.axis_label = ylab
        for f in (self.fig, self.dfig):
            if f.xaxis[0].axis_label != X_UNITS[x_unit]:
                f.xaxis.axis_label = X_UNITS[x_unit]


def _same(a, b, exact=False):
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        return False
    if exact:
        return bool(np.array_equal(a, b, equal_nan=a.dtype.kind in "fc" and b.dtype.kind in "fc"))
    if a.dtype.kind in "fc" and b.dtype.kind in "fc":
        return bool(np.allclose(a, b, rtol=1e-9, atol=0.0, equal_nan=True))
    return bool(np.array_equal(a, b))


def _set_columns(source, data):
    """Replace a table's data, sending only the columns that changed (all if the length did).

    Returns the names of the columns sent.
    """
    old = source.data
    if set(old) != set(data) or any(len(old[k]) != len(data[k]) for k in data):
        source.data = data
        return list(data)
    changed = {k: v for k, v in data.items() if not _same(old[k], v, exact=True)}
    if changed:
        source.data.update(changed)
    return list(changed)


def _set(source, data, limit=2000):
    """Replace a small source's data only if it changed (each change costs a redraw)."""
    old = source.data
    if set(old) == set(data) and all(len(old[k]) == len(data[k]) for k in data) and \
            all(len(data[k]) <= limit for k in data) and all(_same(old[k], data[k]) for k in data):
        return False
    source.data = data
    return True
