"""The plots view of a page: the five panels, their window and zoom, the readouts.

`PlotsView` draws the session state's shown run (and the pinned reference) whenever
the state's `run` changes: one batched update of the Bokeh sources
(`gearcore.plotting.panels.PanelSet`, figures built once); a zoom re-slices the
full-resolution arrays kept on the server; the Pearson readout, the overview strip
and the status line follow a drag's pause (`app.session.Trailing`).  `StatusBar` is
the busy line and the message box above the tabs.
"""

from __future__ import annotations

import time
from functools import partial

import numpy as np
import panel as pn

from gearcore.plotting.frames import PANELS, default_window, frame, x_scale
from gearcore.plotting.panels import PanelSet

from .diagnostics_view import held
from .session import Trailing
from .run import RESONANCE_BAND
from .text import plain

__all__ = ["PlotsView", "StatusBar", "FOCUS_COLOR", "READOUT_CSS", "fixed_height", "pearson_text"]

#: Outline of the plot a lesson points at.
FOCUS_COLOR = "#e67e22"
_BUSY_CSS = """
.gc-spin { display: inline-block; width: 12px; height: 12px; border: 2px solid #1f4e9c;
  border-right-color: transparent; border-radius: 50%; animation: gc-rot 0.8s linear infinite;
  vertical-align: -2px; }
@keyframes gc-rot { to { transform: rotate(360deg); } }
.gc-idle { color: #1e8449; }
.gc-bar { width: 140px; height: 6px; background: #dde3ee; margin-top: 3px; }
.gc-bar > div { height: 6px; background: #1f4e9c; }
"""
#: Wait after a zoom or pan before the window is re-sliced. [ms]
ZOOM_DEBOUNCE_MS = 50
#: The samples the page is sent around the window shown, in window widths on each side
#: (`gearcore.plotting.frames.frame(margin=)`), or None: the whole steady record.  None for
#: now: the overview strip, the readouts and several browser tests read the extremes of the
#: record from the plots' data, and a window of it would need their own data first.
SEND_MARGIN = None
#: A solve shows "solving" on the busy line once it has run this long. [ms]
BUSY_SHOW_MS = 150
#: During a series of answers (a drag), the overview strip, the readout and the status line
#: follow once no answer has come for this long, [ms]
REST_DEBOUNCE_MS = 250
#: or, during a long series, at least this often. [ms]
REST_MAX_WAIT_MS = 1000
#: Heights of the readout and legend lines above the plots: fixed, so that a new text never
#: re-lays out the page (and wrapping at a laptop's width stays inside them). [px]
READOUT_HEIGHT = 58
LEGEND_HEIGHT = 36
READOUT_CSS = """
:host { line-height: 1.25; font-size: 13px; }
"""


def fixed_height(px):
    """A pane's height, fixed (a new text never re-lays out the page) except on a phone's
    width, where its lines wrap more and it takes the height they need.  In a stylesheet,
    not the pane's `height`: Panel writes that on the element, where no rule overrides it."""
    return (f":host {{ height: {px}px; overflow: hidden; }}\n"
            "@media (max-width: 700px) { :host { height: auto; overflow: visible; } }\n")


def pearson_text(v):
    """A Pearson r as the readouts write it ('n/a' where it is not defined)."""
    return "n/a" if not np.isfinite(v) else f"{v:+.3f}"


def _inside(window, run, x_unit):
    """`window` cut to the extent of `run`'s record (None if it does not overlap it).

    A link's window is written with six significant digits, so one that starts at the
    record's first sample reads back a hair before it: it is kept, not replaced by the
    whole record."""
    if window is None:
        return None
    t = np.asarray(run.signals["t"])
    if not len(t):
        return None
    scale = x_scale(run.meta, x_unit)
    e0, e1 = float(t[0]) * scale, float(t[-1]) * scale
    w0, w1 = max(float(window[0]), e0), min(float(window[1]), e1)
    return (w0, w1) if w0 < w1 else None



class StatusBar:
    """The busy line (with the full run's progress) and the message box of a session."""

    def __init__(self, state, doc, live):
        self.state, self.doc, self.live = state, doc, live
        self._busy_pending = self._busy_shown = False
        # One fixed-size pane for the busy indicator and the progress bar: changing its
        # text never changes the page layout (spinner widgets toggling classes or
        # visibility make the browser lay the whole page out again on every solve).
        self.busy = pn.pane.HTML(self._busy_html(False, None), width=150, height=40,
                                 margin=(4, 5), css_classes=["gc-busy"],
                                 stylesheets=[_BUSY_CSS])
        self.alert = pn.pane.Alert("", alert_type="warning", visible=False,
                                   sizing_mode="stretch_width", css_classes=["gc-message"],
                                   margin=(0, 5))
        state.param.watch(self._on_busy, ["busy", "progress"])
        state.param.watch(self._on_message, ["message", "message_kind"])

    @staticmethod
    def _busy_html(busy, progress):
        if not busy:
            return "<div class='gc-idle'>ready</div>"
        if progress is None:
            return "<div class='gc-spin'></div> solving&hellip;"
        pct = int(round(100 * progress))
        return (f"<div class='gc-spin'></div> full run {pct}%"
                f"<div class='gc-bar'><div style='width: {pct}%'></div></div>")

    def _on_busy(self, *events):
        """The busy line: "ready" at once, "solving" only for a solve still running after
        BUSY_SHOW_MS (an answer within a blink, or a drag's stream of them, never flickers
        it: each flip re-lays out the page in the browser)."""
        s = self.state
        if s.busy and self.live and not self._busy_shown:
            if not self._busy_pending:
                self._busy_pending = True
                self.doc.add_timeout_callback(self._busy_show, BUSY_SHOW_MS)
            return
        self._busy_shown = s.busy
        html = self._busy_html(s.busy, s.progress if s.scenario == "full" else None)
        if self.busy.object != html:
            self.busy.object = html

    def _busy_show(self):
        self._busy_pending = False
        if self.state.busy:
            self._busy_shown = True
            self._on_busy()

    def _on_message(self, *events):
        s = self.state
        # messages quote the user's text (link values and keys, file names and contents)
        self.alert.param.update(object=plain(s.message), alert_type=s.message_kind,
                                visible=bool(s.message))


class PlotsView:
    """The five panels of one session and what goes with them (see the module doc).

    Parameters
    ----------
    state : app.state.DashboardState
    doc : bokeh Document or None
    live : bool
        A browser session (timers exist); else everything happens at once.
    tools : widgets put in the tool row above the plots (the downloads).
    on_view : callable
        Called when what the address holds of the view changes (window, clip, reference).
    """

    def __init__(self, state, doc, live, tools=(), on_view=lambda *e: None):
        self.state, self.doc, self.live, self.on_view = state, doc, live, on_view
        self.drawn = None  # (scenario, x_unit, extent, window) of the last frame
        self.link_window = None  # the zoom window of the link opened, until first drawn
        self.lesson_zoom = None  # (generation, window) a lesson step asked for
        self.drawn_listeners = []  # called after each draw or zoom (the compare tab)
        self._zoom_pending = False
        self._setting_range = False
        self._rest, self._rest_key, self._last_shown = None, None, 0.0
        self._rest_timer = Trailing(doc, self._rest_later, REST_DEBOUNCE_MS,
                                    REST_MAX_WAIT_MS) if live else None
        self.plots = PanelSet()
        self._build(tools)
        state.param.watch(self._on_run, ["run", "reference"])
        state.param.watch(self._on_x_unit, ["x_unit"])
        self.plots.x_range.on_change("start", self._on_range)
        self.plots.x_range.on_change("end", self._on_range)

    @property
    def window(self):
        """The x window shown (in the time unit shown), or None before the first run."""
        return tuple(self.drawn["window"]) if self.drawn is not None else None

    def outline(self, signal):
        """Outline the plot of `signal` (None: no plot)."""
        for name, fig in self.plots.figures.items():
            on = name == signal
            color, width = (FOCUS_COLOR, 3) if on else ("#e5e5e5", 1)
            if fig.outline_line_color != color or fig.outline_line_width != width:
                fig.outline_line_color, fig.outline_line_width = color, width

    def _after_draw(self):
        for fn in self.drawn_listeners:
            fn()

    def _build(self, tools):
        s = self.state
        self.status = pn.pane.HTML("", css_classes=["gc-status"], sizing_mode="stretch_width",
                                   margin=(4, 5), stylesheets=[fixed_height(40)])
        self.pin = pn.widgets.Button(name="Pin as reference", button_type="primary",
                                     description="Keep the current run and overlay it in grey on "
                                                 "all five plots until cleared.", width=140,
                                     css_classes=["gc-pin"])
        self.pin.on_click(lambda e: s.pin())
        self.unpin = pn.widgets.Button(name="Clear reference", disabled=True, width=130,
                                       css_classes=["gc-unpin"])
        self.unpin.on_click(lambda e: s.clear_pin())
        self.readout = pn.pane.HTML("", css_classes=["gc-readout"], sizing_mode="stretch_width",
                                    margin=(2, 5), stylesheets=[READOUT_CSS, fixed_height(READOUT_HEIGHT)])
        # one-click windows (gearcore.plotting.frames.WINDOWS)
        self.win_buttons = {}
        for kind, label in (("3T", "3 T"), ("rev", "1 pinion rev."), ("all", "all")):
            # (no tooltip: it would open over the button beside it)
            b = pn.widgets.Button(name=label, width=95 if kind == "rev" else 55,
                                  css_classes=[f"gc-win-{kind}"], margin=(5, 2))
            b.on_click(partial(self.show_window, kind))
            self.win_buttons[kind] = b
        self.clip = pn.widgets.CheckButtonGroup(
            options={"K_d1": "Kd1", "A_d": "Ad"}, value=[], button_style="outline",
            css_classes=["gc-clip"], width=110, margin=(5, 5),
            description="Panels whose y axis spans the 1st to 99th percentile of the window "
                        "(spikes run off the axis; the axis title says so).")
        self.clip.param.watch(self._on_clip, "value")
        self.plot_pane = pn.pane.Bokeh(self.plots.layout, sizing_mode="stretch_width",
                                       css_classes=["gc-plots"])
        meanings = "; ".join(f"{sym}: {meaning} [{unit}]" for _, sym, unit, meaning in PANELS)
        self.plot_legend = pn.pane.HTML(
            f"<small title='The overview strip, then {meanings}'><span style='color: #1f4e9c'>"
            "<b>Blue: current run</b></span> · <span style='color: #e8820c'><b>orange: pinned "
            "reference</b></span> (on top) · <span style='color: #8e44ad'>purple dotted: "
            "tooth-pair boundaries</span> · dashed: operating periods · red / green bars: T and "
            "T_n · wheel: zoom time; box zoom or y wheel (toolbar): zoom y</small>",
            sizing_mode="stretch_width", margin=(0, 5),
            css_classes=["gc-legend"], stylesheets=[READOUT_CSS, fixed_height(LEGEND_HEIGHT)])
        window_row = pn.FlexBox(pn.pane.HTML("<small>window:</small>", width=50, margin=(12, 2)),
                            *self.win_buttons.values(),
                            pn.pane.HTML("<small>y: 1st&ndash;99th pct</small>", width=95,
                                         margin=(12, 2)),
                            self.clip, css_classes=["gc-window-row"])
        self.plots_tab = pn.Column(
            pn.FlexBox(self.pin, self.unpin, window_row, *tools, sizing_mode="stretch_width",
                       css_classes=["gc-plot-tools"]),
            self.readout, self.plot_legend, self.plot_pane, sizing_mode="stretch_width")

    def _on_x_unit(self, event):
        run = self.state.run
        if run is None or self.drawn is None:
            return
        old = self.drawn
        w0, w1 = old["window"]
        f = x_scale(run.meta, event.new) / x_scale(run.meta, event.old)
        self._draw(window=(w0 * f, w1 * f), keep=True)

    def _on_run(self, *events):
        self.unpin.disabled = self.state.reference is None
        keep = all(e.name == "reference" for e in events)
        z, run = self.lesson_zoom, self.state.run
        if z is not None and run is not None and run.generation >= z[0]:
            # the run a lesson asked for: show the step's window
            self.lesson_zoom = None
            self._draw(window=z[1][:2])
        else:
            self._draw(keep=keep)
        if any(e.name == "reference" for e in events):
            self.on_view()

    def _first_window(self, run):
        """The window of a run shown first (or of a new scenario): the link's, else 3 T of
        settled running in the steady view and the whole record of a full run."""
        link, self.link_window = self.link_window, None
        if link is not None:
            return link
        kind = "3T" if run.scenario == "steady" else "all"
        return default_window(run.as_mapping(), self.state.x_unit, kind)

    def show_window(self, kind, event=None):
        run = self.state.run
        if run is None:
            return
        self._draw(window=default_window(run.as_mapping(), self.state.x_unit, kind))

    def _on_clip(self, event):
        self._draw(keep=True)
        self.on_view()

    def _draw(self, window=None, keep=False):
        """Draw the shown run (and reference) in one batch."""
        s = self.state
        run = s.run
        if run is None:
            return
        old = self.drawn
        same = old is not None and old["scenario"] == run.scenario and old["x_unit"] == s.x_unit
        if window is None:
            window = old["window"] if same else self._first_window(run)
        ref = s.reference.as_mapping() if s.reference is not None else None
        hint = None
        if same:
            hint = {n: (f.y_range.start, f.y_range.end) for n, f in self.plots.figures.items()}
        clip = tuple(self.clip.value)
        # a new run: y ranges from the whole record sent (steady axes while a slider is
        # dragged: every rescaled axis redraws its labels); a zoom or pan: from the window
        fr = frame(run.as_mapping(), s.x_unit, _inside(window, run, s.x_unit), ref, y_hint=hint,
                   whole_record=True, clip=clip, y_window=False, margin=SEND_MARGIN)
        self._show(fr, set_window=True, status=self._status_html())
        self.drawn = {"scenario": run.scenario, "x_unit": s.x_unit, "extent": fr["extent"],
                       "window": fr["window"]}
        if old is None or old["window"] != fr["window"]:
            self.on_view()
        self._after_draw()

    def _show(self, fr, set_window=True, overview=True, status=None):
        """One batched update of the sources, ranges and readouts."""
        self._setting_range = True
        try:
            with held(self.doc):
                self.plots.apply(fr, set_window=set_window)
                self._rest_soon(fr, overview, status)
        finally:
            self._setting_range = False

    def _rest_soon(self, fr, overview, status):
        """The overview strip, the Pearson readout and the status line of a shown frame.

        Now for a new run, scenario or unit, or outside a live session; during a
        series of answers (a slider dragged) once none has come for REST_DEBOUNCE_MS,
        and at least every REST_MAX_WAIT_MS (`Trailing`): each of them re-lays out
        the page in the browser, and the five plots are what the drag is about.
        """
        key = (fr["x_unit"], fr["extent"])
        pending = self._rest
        if pending is not None:  # a newer frame replaces a waiting one, not what it was to update
            overview = overview or pending[1]
            status = pending[2] if status is None else status
        self._rest = (fr, overview, status)
        now = time.monotonic()
        series, self._last_shown = now - self._last_shown < REST_DEBOUNCE_MS / 1000, now
        if self._rest_timer is None or key != self._rest_key or not series:
            self._rest_key = key
            self._apply_rest()
        else:
            self._rest_timer.poke()

    def _rest_later(self):
        with held(self.doc):
            self._apply_rest()

    def _apply_rest(self):
        rest, self._rest = self._rest, None
        if rest is None:
            return
        fr, overview, status = rest
        if overview:
            self.plots.apply_overview(fr)
        self.readout.object = self._readout_html(fr)
        if status is not None:
            self.status.object = status

    def _status_html(self):
        run = self.state.run
        text = run.status() if run is not None else ""
        if not text:
            return ""
        lo, hi = RESONANCE_BAND
        return (f"<span title='regime: under for N &lt; {lo}, at for {lo} &le; N &le; {hi}, over for "
                f"N &gt; {hi}'>{text}</span>")

    def _readout_html(self, fr):
        st = fr["stats"]
        w0, w1 = fr["window"]
        unit = "ms" if fr["x_unit"] == "ms" else "T"
        has_ref = self.state.reference is not None

        def pair(key, cls, name):
            ref = f" <span class='gc-r-ref'>(pinned: {pearson_text(st['r_ref_' + key])})</span>" if has_ref else ""
            return f"<span class='{cls}'>r({name}) = {pearson_text(st['r_' + key])}</span>{ref}"

        res = "full resolution" if st["full_resolution"] else f"{st['points']:,} points per plot"
        teeth = "" if st["teeth_shown"] else (f" · {st['teeth_in_window']:,} tooth pairs in view: "
                                              "zoom in to see their boundaries")
        parted = st.get("parted", float("nan"))
        parted_txt = ("n/a" if not np.isfinite(parted) else f"{100 * parted:.1f} %")
        A = st.get("A", float("nan"))
        a_txt = "n/a" if not np.isfinite(A) else f"{A:.4g} N m"
        auto = " (auto)" if self.state.run is not None and self.state.run.params.get("A") == "auto" else ""
        a_ref = ""
        if has_ref and np.isfinite(st.get("A_ref", float("nan"))) and st["A_ref"] != A:
            a_ref = (f"; the pinned run's A_d is drawn with this A too (its own: "
                     f"{st['A_ref']:.4g} N m)")
        return (f"<b>Pearson r</b> over the window {w0:.5g}&ndash;{w1:.5g} {unit}, current run"
                f"{' (pinned reference in brackets)' if has_ref else ''}: "
                f"{pair('Kd_Da', 'gc-r-kd-da', 'K_d, &Delta;a')} · "
                f"{pair('Kd_Dv', 'gc-r-kd-dv', 'K_d, &Delta;v')} "
                f"<small>(+1: rise and fall together, 0: no linear relation)</small><br>"
                f"<span class='gc-parted'>teeth parted (F = 0): {parted_txt} of the window</span> · "
                f"<span class='gc-A'>A = {a_txt}{auto}{a_ref}</span> "
                f"<small>({st['samples']:,} samples, {res}{teeth})</small>")

    # -- zoom: re-slice the full-resolution arrays kept on the server ---------
    def _on_range(self, attr, old, new):
        if self._setting_range or self._zoom_pending:
            return
        self._zoom_pending = True
        if self.live:
            self.doc.add_timeout_callback(self._refine, ZOOM_DEBOUNCE_MS)
        else:
            self._refine()

    def _refine(self):
        self._zoom_pending = False
        run = self.state.run
        if run is None or self.drawn is None:
            return
        xr = self.plots.x_range
        if xr.start is None or xr.end is None or xr.end <= xr.start:
            return
        ref = self.state.reference.as_mapping() if self.state.reference is not None else None
        fr = frame(run.as_mapping(), self.state.x_unit, (xr.start, xr.end), ref, whole_record=True,
                   clip=tuple(self.clip.value), margin=SEND_MARGIN)
        fr["window"] = (float(xr.start), float(xr.end))
        self._show(fr, set_window=False, overview=False)
        self.drawn["window"] = fr["window"]
        self.on_view()
        self._after_draw()
