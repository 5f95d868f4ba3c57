"""The analyst's views of the Diagnostics tab: whole-band spectrum, envelope and cepstrum, run-up.

Each view draws what `gearcore` computes from a signal and a speed, never
from a `Result`:

- `SpectrumView`: the order spectrum of a synchronous average or the amplitude
  spectrum of the housing signal, over the whole band (to Nyquist), on an
  order or a Hz axis, linear or in dB; the strongest mesh harmonics and
  sidebands labelled, every one on hover; a sideband cursor family with its
  amplitudes in a table.
- `EnvelopeCepstrumView`: the fast kurtogram, the envelope spectrum of the
  band it chooses (or of one typed in), the real cepstrum against shaft
  revolutions with both shafts' rahmonics, and a lifter's effect on the spectrum.
- `RunupView`: the spectrogram of the full run, the order map and the Campbell
  diagram of its run-up, and the crossings as a table.  Its data comes from
  `gearcore.diagnostics.analysis.runup_job` (a worker process in the dashboard).

Figures are built once; updates replace ColumnDataSource data.
"""

from __future__ import annotations

import math

import numpy as np
import panel as pn
import param
from bokeh.models import (ColorBar, ColumnDataSource, DataTable, FixedTicker, HoverTool, LabelSet,
                          LinearColorMapper, NumberFormatter, Range1d, Span, TableColumn)
from bokeh.palettes import Viridis256
from bokeh.plotting import figure

from gearcore.diagnostics.cepstrum import lifter_spectrum
from gearcore.diagnostics.envelope import envelope_spectrum
from gearcore.diagnostics.spectra import (SHAFT_CODE, amplitude_spectrum, line_amplitudes, mesh_lines,
                                          order_spectrum, sideband_cursors, strongest)

__all__ = ["SpectrumView", "EnvelopeCepstrumView", "RunupView", "to_db"]

OPTS = dict(height=300, sizing_mode="stretch_width", tools="pan,xwheel_zoom,box_zoom,reset,save",
            active_scroll="xwheel_zoom")
#: Span of dB below the largest line that a dB plot shows. [dB]
DB_RANGE = 100.0
SHAFT_COLOR = {"pinion": "#1f77b4", "wheel": "#2ca02c"}


def num(digits=4):
    """A new formatter of numbers to `digits` decimals (trailing zeros dropped).

    New for every table: a Bokeh model belongs to one document only, and every browser
    page is a document of its own.  A formatter shared by the tables of several pages
    stays in the first page's document; the next page's table cannot take it, so that
    page's document stops taking in new models (its run-up never drew).
    """
    return NumberFormatter(format="0.[" + "0" * digits + "]")


def to_db(a, ref=1.0):
    """20 log10(a/ref) with a floor DB_RANGE below the largest value. [dB]"""
    a = np.asarray(a, dtype=float)
    top = np.nanmax(a) if a.size and np.nanmax(a) > 0 else 1.0
    return 20 * np.log10(np.maximum(a, top * 10 ** (-DB_RANGE / 20)) / ref)


def controls(obj, names, widgets=None, width=180):
    """Widgets of `obj`'s parameters `names` in a box that wraps on narrow pages."""
    p = pn.Param(obj.param, parameters=names, widgets=widgets or {}, show_name=False)
    ws = [p._widgets[n] for n in names]
    for n, w in zip(names, ws):
        w.width = width
        w.css_classes = [*w.css_classes, f"gc-an-{n}"]  # for tests and styles: gc-an-<parameter>
    return pn.FlexBox(*ws, sizing_mode="stretch_width")


def _image_source(name):
    return ColumnDataSource({"image": [], "x": [], "y": [], "dw": [], "dh": []}, name=name)


def _mapper():
    return LinearColorMapper(palette=Viridis256, nan_color=(0, 0, 0, 0))


# ---------------------------------------------------------------------------
class SpectrumView(pn.viewable.Viewer):
    """Whole-band spectrum with line labels and a sideband cursor family."""

    source = param.Selector(default="synchronous average",
                            objects=["synchronous average", "housing signal"],
                            doc="The order spectrum of the average, or the spectrum of the housing signal.")
    axis = param.Selector(default="order", objects=["order", "Hz"], doc="Abscissa.")
    scale = param.Selector(default="dB", objects=["linear", "dB"], doc="Ordinate.")
    extent = param.Selector(default="to 1.3 f_n", objects=["to 1.3 f_n", "to Nyquist"],
                            doc="Abscissa shown: past the mesh mode, or the whole band.")
    labels = param.Integer(default=6, bounds=(0, 40), doc="Strongest lines labelled (the rest on hover).")
    harmonic = param.Integer(default=1, bounds=(1, 200), doc="Mesh harmonic k of the sideband cursors.")
    family = param.Selector(default="pinion", objects=["pinion", "wheel"],
                            doc="Shaft whose orders space the sideband cursors.")
    sidebands = param.Integer(default=3, bounds=(1, 30), doc="Sideband cursors M on each side.")

    def __init__(self, **params):
        super().__init__(**params)
        self._sig = None
        self._build()

    # -- data in: a signal and a speed --------------------------------------
    def show(self, *, average, teeth, shaft, x, fs, shaft_hz, f_n):
        """Draw the spectra of one revolution `average` (of `shaft`, `teeth` teeth) and of the
        housing signal `x` (sampled at `fs` [Hz]); `shaft_hz`: each shaft's speed [Hz],
        `f_n`: the mesh-mode natural frequency [Hz]."""
        self._sig = dict(average=np.asarray(average, dtype=float), teeth=int(teeth), shaft=shaft,
                         x=np.asarray(x, dtype=float), fs=float(fs), shaft_hz=dict(shaft_hz),
                         f_n=float(f_n))
        self._spec_cache = {}
        self.redraw()

    def _spectrum(self):
        s = self._sig
        key = self.source
        if key not in self._spec_cache:
            if key == "synchronous average":
                o, a = order_spectrum(s["average"])
                self._spec_cache[key] = (o * s["shaft_hz"][s["shaft"]], a, 1.0)  # (Hz, amp, min_bins)
            else:
                f, a = amplitude_spectrum(s["x"], s["fs"], "hann")
                self._spec_cache[key] = (f, a, 2.0)
        return self._spec_cache[key]

    @param.depends("source", "axis", "scale", "extent", "labels", "harmonic", "family", "sidebands",
                   watch=True)
    def redraw(self):
        s = self._sig
        if s is None:
            return
        f, amp, min_bins = self._spectrum()
        f_avg = s["shaft_hz"][s["shaft"]]
        f_mesh = s["teeth"] * f_avg
        unit = f_avg if self.axis == "order" else 1.0  # x = f / unit
        xs = f / unit
        y = to_db(amp) if self.scale == "dB" else amp
        floor = float(np.min(y)) if self.scale == "dB" else 0.0
        top_f = s["fs"] / 2 if self.source == "housing signal" else f[-1]
        shown_f = min(1.3 * s["f_n"], top_f) if self.extent == "to 1.3 f_n" else top_f
        # an average holds only its own shaft's orders: the other shaft's sidebands are averaged out
        shafts = ({s["shaft"]: f_avg} if self.source == "synchronous average" else s["shaft_hz"])
        lines = [ln for ln in mesh_lines(f_mesh, shafts, shown_f, sidebands=2, shaft_orders=0)
                 if ln.kind in ("mesh", "sideband")]
        la = line_amplitudes(f, amp, lines)
        la_y = [to_db(amp)[int(np.argmin(np.abs(f - b)))] if self.scale == "dB" else a
                for _, b, a in la]
        top = strongest([a for _, _, a in la], self.labels, [b for _, b, _ in la],
                        min_gap=0.04 * shown_f)  # labels no closer than 4 % of the span
        # the sideband cursor family on this axis
        spacing_hz = s["shaft_hz"][self.family]
        k = self.harmonic
        cur = sideband_cursors(f, amp, k * f_mesh, spacing_hz, self.sidebands, min_bins=min_bins)
        ref = next(c["amplitude"] for c in cur if c["m"] == 0)
        ytop = float(np.max(y)) if y.size else 1.0
        code = SHAFT_CODE[self.family]
        self.src.data = {"x": xs, "y": y, "y0": np.full(xs.size, floor)}
        self.src_lines.data = {"x": [b / unit for _, b, _ in la], "y": la_y,
                               "label": [ln.label for ln, _, _ in la],
                               "amp": [a for _, _, a in la]}
        self.src_lab.data = {"x": [la[i][1] / unit for i in top], "y": [la_y[i] for i in top],
                             "label": [la[i][0].label for i in top]}
        self.src_cur.data = {"x": [c["at"] / unit for c in cur], "y0": [floor] * len(cur),
                             "y1": [ytop] * len(cur), "m": [c["m"] for c in cur]}
        self.src_tab.data = {
            "cursor": [f"{k}xGMF{'+' if c['m'] > 0 else '-' if c['m'] < 0 else ''}"
                       f"{abs(c['m']) if c['m'] else ''}{'x' + code if c['m'] else ''}" for c in cur],
            "at": [c["at"] / unit for c in cur],
            "amplitude": [c["amplitude"] for c in cur],
            "rel_db": [20 * math.log10(c["amplitude"] / ref) if ref and c["amplitude"] > 0
                       else math.nan for c in cur],
        }
        self.fig.x_range.start, self.fig.x_range.end = 0.0, shown_f / unit
        vis = y[f <= shown_f * (1 + 1e-9)]
        ymax = float(np.max(vis)) if vis.size else 1.0
        # room above the strongest line for the upright labels
        self.fig.y_range.start = floor if self.scale == "dB" else 0.0
        self.fig.y_range.end = ymax + 0.3 * (ymax - floor) if self.scale == "dB" else 1.4 * ymax
        self.fig.xaxis.axis_label = ("order of the " + s["shaft"]) if self.axis == "order" else "frequency [Hz]"
        self.fig.yaxis.axis_label = "amplitude [dB re 1 m/s^2]" if self.scale == "dB" else "amplitude [m/s^2]"
        self.fig.title.text = (f"Order spectrum of the average of the {s['shaft']}, to order {f[-1] / f_avg:.0f}"
                               if self.source == "synchronous average" else
                               f"Amplitude spectrum of the housing signal (Hann), to fs/2 = {s['fs'] / 2:.0f} Hz")
        self.fn_span.location = s["f_n"] / unit
        resolved = cur[0]["resolved"]
        self._note.object = (
            f"Cursors at {k}xGMF ± m × the {self.family}'s speed ({spacing_hz:.3f} Hz"
            f" = {spacing_hz / f_avg:.4g} orders of the {s['shaft']}), m = 1..{self.sidebands}; "
            f"dashed red: f_n = {s['f_n']:.0f} Hz. "
            + ("" if resolved else "**Not resolved**: the spacing is under "
               f"{min_bins:g} bin(s) of this spectrum; read the housing signal's spectrum instead."))

    def _build(self):
        w = controls(self, ["source", "axis", "scale", "extent", "labels", "harmonic", "family",
                            "sidebands"],
                     {"labels": {"type": pn.widgets.IntInput}, "harmonic": {"type": pn.widgets.IntInput},
                      "sidebands": {"type": pn.widgets.IntInput}}, width=150)
        self.src = ColumnDataSource({"x": [], "y": [], "y0": []}, name="an-spectrum")
        self.src_lines = ColumnDataSource({"x": [], "y": [], "label": [], "amp": []}, name="an-lines")
        self.src_lab = ColumnDataSource({"x": [], "y": [], "label": []}, name="an-labels")
        self.src_cur = ColumnDataSource({"x": [], "y0": [], "y1": [], "m": []}, name="an-cursors")
        self.src_tab = ColumnDataSource({"cursor": [], "at": [], "amplitude": [], "rel_db": []},
                                        name="an-cursor-table")
        f = figure(title="Spectrum", x_range=Range1d(0, 1), y_range=Range1d(0, 1), **OPTS)
        f.segment("x", "y0", "x", "y", source=self.src, color="#1f77b4", line_width=1)
        f.segment("x", "y0", "x", "y1", source=self.src_cur, color="#9467bd", line_dash="dotted",
                  line_width=1.5)
        r = f.scatter("x", "y", source=self.src_lines, color="#ff7f0e", size=6)
        f.add_tools(HoverTool(renderers=[r], tooltips=[("line", "@label"), ("at", "@x{0.[000]}"),
                                                       ("amplitude", "@amp{0.[0000]} m/s^2")]))
        f.add_layout(LabelSet(x="x", y="y", text="label", source=self.src_lab, text_font_size="8pt",
                              angle=math.pi / 2, x_offset=3, y_offset=6))
        self.fn_span = Span(location=0, dimension="height", line_color="#d62728", line_dash="dashed")
        f.add_layout(self.fn_span)
        self.fig = f
        t = DataTable(source=self.src_tab, height=260, width=360, index_position=None, columns=[
            TableColumn(field="cursor", title="cursor"),
            TableColumn(field="at", title="at (order or Hz)", formatter=num()),
            TableColumn(field="amplitude", title="amplitude [m/s^2]", formatter=num()),
            TableColumn(field="rel_db", title="re k×GMF [dB]", formatter=num(2))])
        self.table = t
        self._note = pn.pane.Markdown("", sizing_mode="stretch_width", css_classes=["gc-an-spectrum-note"])
        self._layout = pn.Column(w, pn.Row(pn.pane.Bokeh(f, sizing_mode="stretch_width"),
                                           pn.Column(pn.pane.Bokeh(t), width=380),
                                           sizing_mode="stretch_width"),
                                 self._note, sizing_mode="stretch_width")

    def __panel__(self):
        return self._layout


# ---------------------------------------------------------------------------
class EnvelopeCepstrumView(pn.viewable.Viewer):
    """Kurtogram, envelope spectrum of a band, real cepstrum and a lifter's effect."""

    band = param.Selector(default="fast kurtogram", objects=["fast kurtogram", "typed in"],
                          doc="How the demodulated band is chosen.")
    f_lo = param.Number(default=2000.0, bounds=(0.0, None), doc="Lower band edge when typed in. [Hz]")
    f_hi = param.Number(default=3000.0, bounds=(0.0, None), doc="Upper band edge when typed in. [Hz]")
    lifter = param.Selector(default="pinion", objects=["none", "pinion", "wheel"],
                            doc="Shaft whose rahmonic family the lifter removes.")

    def __init__(self, **params):
        super().__init__(**params)
        self._sig = None
        self._build()

    def show(self, *, x, fs, shaft_hz, f_n, kurtogram=None, cepstrum=None):
        """Draw for the housing signal `x` (sampled at `fs` [Hz]), each shaft's speed
        `shaft_hz` [Hz] and the mesh-mode frequency `f_n` [Hz] (the lifter's plot reaches
        1.3 f_n); `kurtogram` (a `gearcore.diagnostics.envelope.Kurtogram`) and `cepstrum`
        (``gearcore.diagnostics.analysis.cepstrum_view``) if computed elsewhere."""
        from gearcore.diagnostics.analysis import cepstrum_view
        from gearcore.diagnostics.envelope import fast_kurtogram

        x = np.asarray(x, dtype=float)
        self._sig = dict(x=x, fs=float(fs), shaft_hz=dict(shaft_hz), f_n=float(f_n),
                         kg=kurtogram if kurtogram is not None else fast_kurtogram(x, fs),
                         cep=cepstrum if cepstrum is not None else cepstrum_view(x, fs, shaft_hz))
        self._draw_kurtogram()
        self._draw_cepstrum()
        self.redraw_envelope()
        self.redraw_lifter()

    def _draw_kurtogram(self):
        kg = self._sig["kg"]
        K = np.asarray(kg.kurtosis, dtype=np.float32)
        self.src_kg.data = {"image": [K], "x": [0.0], "y": [-0.5], "dw": [float(kg.f_edges[-1])],
                            "dh": [float(K.shape[0])]}
        self.kg_mapper.low, self.kg_mapper.high = 0.0, float(max(np.nanmax(K), 1.0))
        self.fig_kg.yaxis.ticker = FixedTicker(ticks=list(range(len(kg.levels))))
        self.fig_kg.yaxis.major_label_overrides = {i: f"{lv:g}" for i, lv in enumerate(kg.levels)}
        self.fig_kg.y_range.start, self.fig_kg.y_range.end = len(kg.levels) - 0.5, -0.5
        self.fig_kg.x_range.start, self.fig_kg.x_range.end = 0.0, float(kg.f_edges[-1])
        row = int(np.flatnonzero(np.isclose(kg.levels, kg.best_level))[0])
        self.src_kg_best.data = {"left": [kg.band[0]], "right": [kg.band[1]], "top": [row - 0.5],
                                 "bottom": [row + 0.5]}

    @param.depends("band", "f_lo", "f_hi", watch=True)
    def redraw_envelope(self):
        s = self._sig
        if s is None:
            return
        kg = s["kg"]
        if self.band == "fast kurtogram":
            lo, hi = kg.band
            how = f"the fast kurtogram's band (level {kg.best_level:g}, spectral kurtosis {kg.best:.3g})"
        else:
            lo, hi = self.f_lo, self.f_hi
            how = "the band typed in"
        try:
            f, A, _ = envelope_spectrum(s["x"], s["fs"], lo, hi)
        except ValueError as exc:
            self._env_note.object = f"**No envelope:** {exc}"
            return
        fp = s["shaft_hz"]["pinion"]
        keep = f <= 12 * fp
        self.src_env.data = {"f": f[keep], "amp": A[keep], "order": f[keep] / fp}
        marks = {"f": [], "shaft": [], "text": [], "color": []}
        for name, fr in s["shaft_hz"].items():
            for j in range(1, 13):
                if j * fr <= 12 * fp:
                    marks["f"].append(j * fr)
                    marks["shaft"].append(name)
                    marks["text"].append(f"{j}x{SHAFT_CODE[name]}")
                    marks["color"].append(SHAFT_COLOR[name])
        self.src_env_marks.data = marks
        self.src_band.data = {"left": [lo], "right": [hi]}
        top = float(np.argmax(A[keep]))
        self._env_note.object = (f"Band {lo:.0f} to {hi:.0f} Hz: {how}. Strongest envelope line "
                                 f"{f[keep][int(top)]:.2f} Hz = pinion order {f[keep][int(top)] / fp:.3f}.")

    def _draw_cepstrum(self):
        s = self._sig
        cep = s["cep"]
        fp = s["shaft_hz"]["pinion"]
        rev = cep["q"] * fp
        keep = (rev > 0.05) & (rev <= 10.0)
        self.src_cep.data = {"rev": rev[keep], "c": cep["c"][keep]}
        marks = {"rev": [], "c": [], "text": [], "color": [], "yo": []}
        for name, rows in cep["rahmonics"].items():
            for r in rows:
                marks["rev"].append(r["quefrency_s"] * fp)
                marks["c"].append(r["value"])
                marks["text"].append(f"{r['j']} rev {SHAFT_CODE[name]}")
                marks["color"].append(SHAFT_COLOR[name])
                marks["yo"].append(8 if name == "pinion" else 22)  # two shafts' labels apart
        self.src_cep_marks.data = marks
        c = cep["c"][keep]
        top = max(float(np.max(c)), max(marks["c"], default=0.0))
        self.fig_cep.y_range.start, self.fig_cep.y_range.end = float(np.min(c)), 1.35 * top
        self.fig_cep.x_range.start = 0.0
        self.fig_cep.x_range.end = min(max(marks["rev"], default=5.0) + 0.8, float(rev[keep][-1]))

    @param.depends("lifter", watch=True)
    def redraw_lifter(self):
        s = self._sig
        if s is None:
            return
        none = self.lifter == "none"
        f, before, after = lifter_spectrum(s["x"], s["fs"], s["shaft_hz"]["pinion" if none else self.lifter],
                                           count=0 if none else None)
        if none:
            after = before
        keep = f <= min(s["fs"] / 2, 1.3 * s["f_n"])
        self.src_lift.data = {"f": f[keep], "before": to_db(before[keep]), "after": to_db(after[keep])}
        self.fig_lift.title.text = (f"Lifter: the {self.lifter}'s rahmonics removed, its effect on the spectrum"
                                    if self.lifter != "none" else "Spectrum (no lifter)")

    def _build(self):
        w = controls(self, ["band", "f_lo", "f_hi", "lifter"],
                     {"f_lo": {"type": pn.widgets.FloatInput}, "f_hi": {"type": pn.widgets.FloatInput}})
        opts = dict(OPTS, height=260)
        self.src_kg = _image_source("an-kurtogram")
        self.src_band = ColumnDataSource({"left": [], "right": []})
        self.kg_mapper = _mapper()
        fk = figure(title="Fast kurtogram: spectral kurtosis by band", x_axis_label="frequency [Hz]",
                    y_axis_label="level", x_range=Range1d(0, 1), y_range=Range1d(1, 0), **opts)
        fk.image(image="image", x="x", y="y", dw="dw", dh="dh", source=self.src_kg,
                 color_mapper=self.kg_mapper)
        self.src_kg_best = ColumnDataSource({"left": [], "right": [], "top": [], "bottom": []},
                                            name="an-kurtogram-best")
        fk.quad(left="left", right="right", top="top", bottom="bottom", source=self.src_kg_best,
                fill_alpha=0, line_color="#d62728", line_width=2)
        fk.add_layout(ColorBar(color_mapper=self.kg_mapper, title="kurtosis [-]", width=10), "right")
        self.fig_kg = fk
        self.src_env = ColumnDataSource({"f": [], "amp": [], "order": []}, name="an-envelope")
        self.src_env_marks = ColumnDataSource({"f": [], "shaft": [], "text": [], "color": []},
                                              name="an-envelope-marks")
        fe = figure(title="Envelope spectrum of the band", x_axis_label="modulation frequency [Hz]",
                    y_axis_label="amplitude [m/s^2]", **opts)
        fe.ray(x="f", y=0, length=0, angle=math.pi / 2, source=self.src_env_marks, color="color",
               line_dash="dotted", alpha=0.6)
        r = fe.line("f", "amp", source=self.src_env, color="#333333")
        fe.add_tools(HoverTool(renderers=[r], tooltips=[("f", "@f{0.00} Hz"), ("pinion order", "@order{0.000}"),
                                                        ("amplitude", "@amp{0.[0000]}")]))
        self.src_cep = ColumnDataSource({"rev": [], "c": []}, name="an-cepstrum")
        self.src_cep_marks = ColumnDataSource({"rev": [], "c": [], "text": [], "color": [], "yo": []},
                                              name="an-rahmonics")
        fc = figure(title="Real cepstrum: rahmonics of the pinion (blue) and the wheel (green)",
                    x_axis_label="quefrency [pinion revolutions]", y_axis_label="cepstrum [-]",
                    x_range=Range1d(0, 1), y_range=Range1d(0, 1), **opts)
        self.fig_cep = fc
        fc.line("rev", "c", source=self.src_cep, color="#333333")
        rm = fc.scatter("rev", "c", source=self.src_cep_marks, color="color", size=8)
        fc.add_tools(HoverTool(renderers=[rm], tooltips=[("rahmonic", "@text"), ("at", "@rev{0.000} rev"),
                                                         ("value", "@c{0.0000}")]))
        fc.add_layout(LabelSet(x="rev", y="c", text="text", source=self.src_cep_marks,
                               text_font_size="8pt", y_offset="yo", text_color="color"))
        self.src_lift = ColumnDataSource({"f": [], "before": [], "after": []}, name="an-lifter")
        fl = figure(title="Lifter", x_axis_label="frequency [Hz]", y_axis_label="amplitude [dB re 1 m/s^2]",
                    **opts)
        fl.line("f", "before", source=self.src_lift, color="#aaaaaa", legend_label="before")
        fl.line("f", "after", source=self.src_lift, color="#1f77b4", legend_label="after the lifter")
        fl.legend.location = "bottom_left"
        fl.legend.click_policy = "hide"
        self.fig_lift = fl
        self._env_note = pn.pane.Markdown("", sizing_mode="stretch_width", css_classes=["gc-an-envelope-note"])
        row = dict(sizing_mode="stretch_width")
        self._layout = pn.Column(
            w, self._env_note,
            pn.Row(pn.pane.Bokeh(fk, **row), pn.pane.Bokeh(fe, **row), **row),
            pn.Row(pn.pane.Bokeh(fc, **row), pn.pane.Bokeh(fl, **row), **row), **row)

    def __panel__(self):
        return self._layout


# ---------------------------------------------------------------------------
class RunupView(pn.viewable.Viewer):
    """Spectrogram of the full run, order map and Campbell diagram of its run-up."""

    def __init__(self, **params):
        super().__init__(**params)
        self.data = None
        self._build()

    def show(self, d):
        """Draw a `gearcore.diagnostics.analysis.runup_job` answer."""
        self.data = d
        t, f, S = d["t"], d["f"], d["spectrogram"]
        dt = float(t[1] - t[0]) if t.size > 1 else 1.0
        df = float(f[1] - f[0])
        self.src_spec.data = {"image": [S], "x": [float(t[0]) - dt / 2], "y": [-df / 2],
                              "dw": [float(t[-1] - t[0]) + dt], "dh": [float(f[-1]) + df]}
        e = d["speed_edges"] * 60  # rpm
        o = d["orders"]
        do = float(o[1] - o[0])
        self.src_order.data = {"image": [d["order_map"]], "x": [0.0], "y": [-do / 2],
                               "dw": [float(e[-1])], "dh": [float(o[-1]) + do]}
        fm = d["f_map"]
        dfm = float(fm[1] - fm[0])
        self.src_camp.data = {"image": [d["speed_map"]], "x": [0.0], "y": [-dfm / 2],
                              "dw": [float(e[-1])], "dh": [float(fm[-1]) + dfm]}
        top = float(np.nanmax(S))
        for mp in (self.map_spec, self.map_order, self.map_camp):
            mp.low, mp.high = top - 60.0, top
        op = d["speed_op_hz"] * 60
        z1 = d["z1"]
        ks = list(range(1, d["harmonics"] + 1))
        self.src_mesh.data = {"x0": [0.0] * len(ks), "y0": [0.0] * len(ks), "x1": [op] * len(ks),
                              "y1": [k * z1 * d["speed_op_hz"] for k in ks],
                              "label": [f"{k}xGMF" for k in ks]}
        fn = [float(v) for i, v in enumerate(d["natural_hz"]) if v > 1e-6 * max(d["natural_hz"])]
        self.src_fn.data = {"x0": [0.0] * len(fn), "x1": [float(e[-1])] * len(fn), "y": fn,
                            "label": [f"f = {v:.0f} Hz" for v in fn]}
        cr = d["crossings"]
        show = [c for c in cr if c["mode"] == d["mesh_mode"] or c["harmonic"] == 1]
        self.src_cross.data = {"rpm": [c["speed_rpm"] for c in cr], "f": [c["frequency_hz"] for c in cr],
                               "k": [c["harmonic"] for c in cr], "mode": [c["mode"] for c in cr],
                               "text": [f"k={c['harmonic']}: {c['speed_rpm']:.0f} rpm" for c in cr]}
        self.src_cross_lab.data = {"rpm": [c["speed_rpm"] for c in show],
                                   "f": [c["frequency_hz"] for c in show],
                                   "text": [f"{c['speed_rpm']:.0f} rpm" for c in show]}
        self.src_table.data = {"mode": [c["mode"] for c in cr], "k": [c["harmonic"] for c in cr],
                               "speed_hz": [c["speed_hz"] for c in cr],
                               "rpm": [c["speed_rpm"] for c in cr], "f": [c["frequency_hz"] for c in cr]}
        mid = 0.5 * (e[1:] + e[:-1])
        self.src_kd.data = {"rpm": mid, "Kd": d["kd_speed"]}
        mesh_rpm = [c["speed_rpm"] for c in cr if c["mode"] == d["mesh_mode"]]
        self.src_kd_cross.data = {"rpm": mesh_rpm}
        for fig in (self.fig_order, self.fig_camp, self.fig_kd):
            fig.x_range.start, fig.x_range.end = 0.0, float(e[-1])
        self.fig_spec.x_range.start, self.fig_spec.x_range.end = float(t[0]) - dt / 2, float(t[-1]) + dt / 2
        self.fig_spec.y_range.start, self.fig_spec.y_range.end = 0.0, float(f[-1])
        self.fig_order.y_range.start, self.fig_order.y_range.end = 0.0, float(o[-1])
        self.fig_camp.y_range.start, self.fig_camp.y_range.end = 0.0, float(fm[-1])
        kp = d["kd_peak"]
        self._note.object = (
            f"Full run, {d['samples']:,} samples at {d['fs']:.0f} Hz; run-up (period 1) to "
            f"{e[-1]:.0f} rpm; views computed in {d['seconds'] * 1e3:.0f} ms. Colour: dB re 1 m/s^2, "
            f"60 dB range. The run-up's largest K_d, {kp['Kd']:.3f}, is at {kp['speed_hz'] * 60:.0f} rpm; "
            f"the mesh mode ({d['natural_hz'][d['mesh_mode']]:.0f} Hz) is crossed by harmonics "
            + ", ".join(f"k = {c['harmonic']} at {c['speed_rpm']:.0f} rpm" for c in cr
                        if c["mode"] == d["mesh_mode"]) + ".")

    def _build(self):
        opts = dict(OPTS, height=280)
        self.src_spec = _image_source("an-spectrogram")
        self.src_order = _image_source("an-order-map")
        self.src_camp = _image_source("an-campbell-map")
        self.map_spec, self.map_order, self.map_camp = _mapper(), _mapper(), _mapper()
        fs_ = figure(title="Spectrogram of the full run's housing signal", x_axis_label="time [s]",
                     y_axis_label="frequency [Hz]", x_range=Range1d(0, 1), y_range=Range1d(0, 1), **opts)
        fs_.image(image="image", x="x", y="y", dw="dw", dh="dh", source=self.src_spec,
                  color_mapper=self.map_spec)
        fs_.add_layout(ColorBar(color_mapper=self.map_spec, title="dB", width=10), "right")
        self.fig_spec = fs_
        fo = figure(title="Order map of the run-up", x_axis_label="pinion speed [rpm]",
                    y_axis_label="order of the pinion", x_range=Range1d(0, 1), y_range=Range1d(0, 1), **opts)
        fo.image(image="image", x="x", y="y", dw="dw", dh="dh", source=self.src_order,
                 color_mapper=self.map_order)
        self.fig_order = fo
        fc = figure(title="Campbell diagram: mesh harmonics k·z1·f against the natural frequencies",
                    x_axis_label="pinion speed [rpm]", y_axis_label="frequency [Hz]",
                    x_range=Range1d(0, 1), y_range=Range1d(0, 1), **opts)
        fc.image(image="image", x="x", y="y", dw="dw", dh="dh", source=self.src_camp,
                 color_mapper=self.map_camp)
        self.src_mesh = ColumnDataSource({"x0": [], "y0": [], "x1": [], "y1": [], "label": []},
                                         name="an-mesh-lines")
        fc.segment("x0", "y0", "x1", "y1", source=self.src_mesh, color="white", line_width=1, alpha=0.8)
        self.src_fn = ColumnDataSource({"x0": [], "x1": [], "y": [], "label": []}, name="an-natural")
        fc.segment("x0", "y", "x1", "y", source=self.src_fn, color="#ff7f0e", line_dash="dashed",
                   line_width=1.5)
        self.src_cross = ColumnDataSource({"rpm": [], "f": [], "k": [], "mode": [], "text": []},
                                          name="an-crossings")
        rc = fc.scatter("rpm", "f", source=self.src_cross, marker="circle", size=8, fill_color="#d62728",
                        line_color="white")
        fc.add_tools(HoverTool(renderers=[rc], tooltips=[("crossing", "@text"), ("mode", "@mode"),
                                                         ("f", "@f{0} Hz")]))
        self.src_cross_lab = ColumnDataSource({"rpm": [], "f": [], "text": []})
        fc.add_layout(LabelSet(x="rpm", y="f", text="text", source=self.src_cross_lab, text_color="white",
                               text_font_size="8pt", angle=math.pi / 2, x_offset=-4, y_offset=8))
        self.fig_camp = fc
        self.src_kd = ColumnDataSource({"rpm": [], "Kd": []}, name="an-kd-speed")
        self.src_kd_cross = ColumnDataSource({"rpm": []})
        fk = figure(title="Largest K_d in each speed bin of the run-up; dashed: crossings of the mesh mode",
                    x_axis_label="pinion speed [rpm]", y_axis_label="K_d [-]", x_range=Range1d(0, 1),
                    **dict(opts, height=200))
        fk.line("rpm", "Kd", source=self.src_kd, color="#333333")
        fk.ray(x="rpm", y=0, length=0, angle=math.pi / 2, source=self.src_kd_cross, color="#d62728",
               line_dash="dashed")
        self.fig_kd = fk
        self.src_table = ColumnDataSource({"mode": [], "k": [], "speed_hz": [], "rpm": [], "f": []},
                                          name="an-crossing-table")
        t = DataTable(source=self.src_table, height=250, width=380, index_position=None, columns=[
            TableColumn(field="mode", title="mode"), TableColumn(field="k", title="harmonic k"),
            TableColumn(field="speed_hz", title="speed [rev/s]", formatter=num()),
            TableColumn(field="rpm", title="speed [rpm]", formatter=num(2)),
            TableColumn(field="f", title="frequency [Hz]", formatter=num(2))])
        self._note = pn.pane.Markdown("*Computing the full run...*", sizing_mode="stretch_width",
                                      css_classes=["gc-an-runup-note"])
        row = dict(sizing_mode="stretch_width")
        self._layout = pn.Column(
            self._note,
            pn.Row(pn.pane.Bokeh(fs_, **row), pn.pane.Bokeh(fo, **row), **row),
            pn.Row(pn.Column(pn.pane.Bokeh(fc, **row), pn.pane.Bokeh(fk, **row), **row),
                   pn.Column(pn.pane.Bokeh(t), width=400), **row), **row)

    def __panel__(self):
        return self._layout
