"""The Diagnostics tab: synchronous summation of the measured-like signal, and its indicators.

`DiagnosticsView` takes the dashboard's current parameters (a `gearcore.Result`,
the state's `Run`, a `GearboxParams` or a plain dict, through `show`) and
shows, for the revolutions and noise chosen with its own controls:

- the synchronous average of the measured-like housing signal beside the ideal
  one (the same average without noise and other sources);
- the residual and difference signals;
- a table of the condition indicators against a healthy baseline (the same
  gearbox without its faults, same seed), with their warning and alarm limits
  (`gearcore.diagnostics.indicators.LIMITS`), each value coloured by its state;
- the analyst's views (app/analysis_view.py): the whole-band spectrum with
  sideband cursors, the envelope and the cepstrum, and the full run's run-up
  (computed when its tab is first shown).

Figures are built once; every update replaces ColumnDataSource data inside
`held`.  The work is `gearcore.diagnostics.indicators.diagnose` (a steady run long
enough for the revolutions chosen, and one for the baseline).  In the dashboard
it runs in the solver's worker processes (``compute``), so the server stays
responsive for every session; an answer older than the newest request is dropped.
"""

from __future__ import annotations

import asyncio
import math
from contextlib import contextmanager

import panel as pn
import param
from bokeh.models import ColumnDataSource, CustomJS, DataTable, NumberFormatter, TableColumn
from bokeh.plotting import figure

import gearcore
from gearcore.diagnostics.analysis import diagnose_job, diagnose_views_job, runup_job
from gearcore.diagnostics.indicators import INDICATORS

from .analysis_view import EnvelopeCepstrumView, RunupView, SpectrumView, controls

from .text import plain
from .runner import JobCancelled

__all__ = ["DiagnosticsView", "params_of", "diagnose_job", "held", "on_doc"]


@contextmanager
def held(doc=None):
    """One batch of changes to a document's models, sent as one patch on exit.

    Bokeh's own hold on the document (`doc`, else Panel's current one): the
    changes go out as one patch when the block ends, whether or not the page has
    reported itself ready (``pn.io.hold`` dropped the changes made before that).
    """
    doc = doc if doc is not None else pn.state.curdoc
    if doc is None or doc.callbacks.hold_value:
        yield
        return
    if pn.state._connected.get(doc):
        # the page is connected: Panel sends the batch as one message
        with pn.io.hold(doc):
            yield
        return
    doc.hold("combine")
    try:
        yield
    finally:
        doc.unhold()


def on_doc(doc, fn, *args):
    """Call ``fn(*args)`` holding `doc`'s lock (a next-tick callback of a served page).

    An answer from a worker process arrives in a task of the event loop, outside any
    document callback; Bokeh accepts model changes of a served page only inside one.
    """
    if doc is not None and doc.session_context is not None:
        doc.add_next_tick_callback(lambda: fn(*args))
    else:
        fn(*args)


#: Background of an indicator's value by its state against the limits.
STATUS_COLOR = {"ok": "#dff0d8", "warning": "#fcf0c4", "alarm": "#f5c6cb", "unknown": None}
#: The inner tabs, in order.
INNER_TABS = ("Average and indicators", "Spectrum", "Envelope and cepstrum", "Run-up")


def params_of(obj):
    """A `GearboxParams` from a Result, a Run (``.params`` dict), GearboxParams or dict."""
    if obj is None:
        return gearcore.GearboxParams()
    if isinstance(obj, gearcore.GearboxParams):
        return obj.copy()
    if isinstance(obj, dict):
        return gearcore.GearboxParams.from_dict(obj)
    p = getattr(obj, "params", None)
    if isinstance(p, gearcore.GearboxParams):
        return p.copy()
    if isinstance(p, dict) and p:
        return gearcore.GearboxParams.from_dict(p)
    raise ValueError(f"Cannot take parameters from {type(obj).__name__}.")


class DiagnosticsView(pn.viewable.Viewer):
    """Synchronous summation, residual, order spectrum and indicators of the current gearbox."""

    revolutions = param.Integer(default=10, bounds=(1, 100), doc="Revolutions summed.")
    snr_db = param.Number(default=20.0, bounds=(-10.0, 60.0), step=1.0,
                          doc="Signal-to-noise ratio of the sensor noise. [dB]")
    seed = param.Integer(default=0, bounds=(0, 2 ** 31 - 1), doc="Seed of the signal's random parts.")
    shaft = param.Selector(default="pinion", objects=["pinion", "wheel"], doc="Shaft averaged.")
    message = param.String(default="", doc="Last error, or ''.")

    def __init__(self, source=None, compute=None, auto=True, **params):
        """`compute`: ``await compute(fn, *args)`` runs ``fn(*args)`` elsewhere (a worker
        process); without it the work is done in place.  `auto`: diagnose at once."""
        super().__init__(**params)
        self._p = params_of(source)
        self._compute = compute
        self._gen = 0
        self._gen_runup = 0
        self._runup_of = None  # the parameters the run-up shows (or is computing)
        self.diagnosis = None
        self.runup = None
        self._build()
        if auto:
            self.refresh()

    # -- public --------------------------------------------------------------
    def show(self, source):
        """Diagnose the parameters of `source` (Result, Run, GearboxParams or dict)."""
        try:
            self._p = params_of(source)
        except ValueError as exc:
            self.message = str(exc)
            return
        self.refresh()

    @param.depends("revolutions", "snr_db", "seed", "shaft", watch=True)
    def refresh(self):
        """Recompute and redraw for the current parameters and controls."""
        self._gen += 1
        args = (self._p.to_dict(), self.revolutions, self.snr_db, self.seed, self.shaft)
        self._busy(True)
        self._run(diagnose_views_job, args, "_gen", self._done)
        if self._inner.active == INNER_TABS.index("Run-up"):
            self.refresh_runup()

    def refresh_runup(self, force=False):
        """Compute the full run's run-up views, unless they are of the current parameters."""
        args = (self._p.to_dict(), self.snr_db, self.seed)
        key = repr(args)
        if key == self._runup_of and not force:
            return
        self._runup_of = key
        self._gen_runup += 1
        self.runup_view._note.object = "*Computing the full run...*"
        self._run(runup_job, args, "_gen_runup", self._done_runup)

    def _on_inner(self, event):
        if event.new == INNER_TABS.index("Run-up"):
            self.refresh_runup()

    def _run(self, fn, args, gen_name, done):
        """Run the job ``fn(*args)`` here, or in a worker through `compute`; `done` takes its answer
        unless a newer request (counter `gen_name`) came meanwhile.  The tab's one call site."""
        gen = getattr(self, gen_name)
        if self._compute is None:
            try:
                out = fn(*args)
            except (ValueError, gearcore.SimulationError) as exc:
                self._failed(exc)
                return
            done(out)
        else:
            asyncio.get_event_loop().create_task(
                self._run_elsewhere(fn, args, gen_name, gen, done, pn.state.curdoc))

    async def _run_elsewhere(self, fn, args, gen_name, gen, done, doc):
        try:
            # one lane per kind of request (the diagnosis, the run-up): a newer request of
            # the same kind replaces the older, and the run-up does not cancel the diagnosis
            out = await self._compute(fn, *args, lane=f"diagnostics.{gen_name}")
        except JobCancelled:
            return  # a newer request of the same kind took its place; its answer follows
        except (ValueError, gearcore.SimulationError) as exc:
            on_doc(doc, self._answer, gen_name, gen, self._failed, exc)
            return
        except Exception as exc:  # noqa: BLE001 - a crashed worker: say so, keep the page
            on_doc(doc, self._answer, gen_name, gen, self._failed,
                   f"the worker failed ({type(exc).__name__}); change a value to try again")
            return
        on_doc(doc, self._answer, gen_name, gen, done, out)

    def _answer(self, gen_name, gen, fn, arg):
        if gen == getattr(self, gen_name):  # an older answer than the newest request is dropped
            fn(arg)

    def _busy(self, on):
        if on:  # the answer (or the failure) replaces the text
            self._status.object = "*Diagnosing...*"

    def _failed(self, exc):
        self.message = str(exc)
        self._status.object = f"**Not diagnosed:** {plain(exc)}"

    def _done(self, out):
        d, views = out
        self.message = ""
        self.diagnosis = d
        self._draw(d)
        m, avg = d.measurement, d.average
        f_n = d.result.meta["f_n"]
        with held():
            self.spectrum_view.show(average=avg.x, teeth=avg.teeth, shaft=avg.shaft, x=m.x, fs=m.fs,
                                    shaft_hz=m.shaft_hz, f_n=f_n)
            self.envelope_view.show(x=m.x, fs=m.fs, shaft_hz=m.shaft_hz, f_n=f_n,
                                    kurtogram=views["kurtogram"], cepstrum=views["cepstrum"])

    def _done_runup(self, out):
        self.runup = out
        with held():
            self.runup_view.show(out)

    # -- building ------------------------------------------------------------
    def _build(self):
        w = controls(self, ["revolutions", "snr_db", "seed", "shaft"],
                     {"revolutions": {"type": pn.widgets.IntSlider, "throttled": True},
                      "snr_db": {"type": pn.widgets.FloatSlider, "throttled": True}}, width=220)
        opts = dict(height=260, sizing_mode="stretch_width", tools="pan,wheel_zoom,box_zoom,reset")
        self.src_avg = ColumnDataSource({"x": [], "tsa": [], "ideal": []}, name="diag-average")
        self.src_res = ColumnDataSource({"x": [], "residual": [], "difference": []})
        f1 = figure(title="Synchronous average of the housing signal", x_axis_label="teeth passed",
                    y_axis_label="a_h [m/s^2]", **opts)
        f1.line("x", "ideal", source=self.src_avg, color="#999999", line_width=2,
                legend_label="ideal (no noise, no other sources)")
        f1.line("x", "tsa", source=self.src_avg, color="#1f77b4", legend_label="measured-like")
        f1.legend.location = "top_left"
        f1.legend.click_policy = "hide"
        f2 = figure(title="Residual and difference signals", x_axis_label="teeth passed",
                    y_axis_label="[m/s^2]", x_range=f1.x_range, **opts)
        f2.line("x", "residual", source=self.src_res, color="#d62728", legend_label="residual")
        f2.line("x", "difference", source=self.src_res, color="#2ca02c", legend_label="difference")
        f2.legend.location = "top_left"
        f2.legend.click_policy = "hide"
        num = NumberFormatter(format="0.[000]")
        self.src_ind = ColumnDataSource({"name": [], "value": [], "healthy": [], "ratio": [], "warning": [],
                                         "alarm": [], "status": [], "bg": [], "source": [],
                                         "meaning": []}, name="diag-indicators")
        coloured = NumberFormatter(format="0.[000]", background_color="bg")
        table = DataTable(source=self.src_ind, height=320, sizing_mode="stretch_width",
                          index_position=None, columns=[
                              TableColumn(field="name", title="indicator", width=100),
                              TableColumn(field="value", title="this gearbox", formatter=coloured, width=90),
                              TableColumn(field="status", title="state", width=70),
                              TableColumn(field="healthy", title="healthy baseline", formatter=num, width=90),
                              TableColumn(field="ratio", title="ratio", formatter=num, width=70),
                              TableColumn(field="warning", title="warning", formatter=num, width=70),
                              TableColumn(field="alarm", title="alarm", formatter=num, width=70),
                              TableColumn(field="source", title="limits from", width=420),
                              TableColumn(field="meaning", title="meaning", width=360)])
        # Bokeh's table redraws when its view's row indices change; new values in as many
        # rows leave them equal, so the table kept the old run's numbers: redraw on new data
        self.src_ind.js_on_change("data", CustomJS(args={"table": table},
                                                   code="table.view.change.emit()"))
        self._figures = (f1, f2)  # the spectrum is the Spectrum tab's
        self._status = pn.pane.Markdown("", sizing_mode="stretch_width")
        self.spectrum_view = SpectrumView()
        self.envelope_view = EnvelopeCepstrumView()
        self.runup_view = RunupView()
        first = pn.Column(
            pn.Row(pn.pane.Bokeh(f1, sizing_mode="stretch_width"),
                   pn.pane.Bokeh(f2, sizing_mode="stretch_width"), sizing_mode="stretch_width"),
            pn.pane.Bokeh(table, sizing_mode="stretch_width"),
            sizing_mode="stretch_width")
        self._inner = pn.Tabs(*zip(INNER_TABS, (first, self.spectrum_view, self.envelope_view,
                                                self.runup_view)),
                              dynamic=True, sizing_mode="stretch_width", css_classes=["gc-diag-tabs"])
        self._inner.param.watch(self._on_inner, "active")
        self._layout = pn.Column(w, self._status, self._inner, sizing_mode="stretch_width")

    def _draw(self, d):
        avg, ideal = d.average, d.ideal
        x = avg.angle / (2 * math.pi) * avg.teeth  # teeth passed since the tachometer mark
        ind = d.indicators
        base = d.baseline or {}
        with held():
            self.src_avg.data = {"x": x, "tsa": avg.x, "ideal": ideal.x}
            self.src_res.data = {"x": x, "residual": avg.residual(), "difference": avg.difference()}
            lim, state = d.limits(), d.status()
            self.src_ind.data = {
                "name": list(INDICATORS),
                "value": [ind[k] for k in INDICATORS],
                "healthy": [base.get(k, math.nan) for k in INDICATORS],
                "ratio": [ind[k] / base[k] if base.get(k) else math.nan for k in INDICATORS],
                "warning": [math.nan if lim[k]["warning"] is None else lim[k]["warning"]
                            for k in INDICATORS],
                "alarm": [math.nan if lim[k]["alarm"] is None else lim[k]["alarm"] for k in INDICATORS],
                "status": [state[k] for k in INDICATORS],
                "bg": [STATUS_COLOR[state[k]] for k in INDICATORS],
                "source": [lim[k]["source"] for k in INDICATORS],
                "meaning": list(INDICATORS.values()),
            }
        m = d.result.meta
        faults = d.result.params.faults
        self._status.object = (
            f"{avg.revolutions} revolutions of the {avg.shaft} ({avg.teeth} teeth) at "
            f"{avg.shaft_hz * 60:.1f} rpm, mesh {m['f_mesh']:.1f} Hz, N = {m['N']:.3f}; "
            f"SNR {self.snr_db:g} dB; faults: {len(faults) or 'none'}")

    def __panel__(self):
        return self._layout
