"""The Measurement tab: a recorder's file, its synchronous average, and the fit.

`MeasurementView` takes a file (chunked upload, up to `MAX_MEASUREMENT_BYTES`),
reads and averages it in a worker process (`gearcore.diagnostics.measurement.analyse_bytes`)
and shows:

- the raw housing acceleration with the tachometer's revolution marks;
- the synchronous average beside the model's for the dashboard's current
  parameters, seen through the transfer path estimated from the measurement
  (`gearcore.diagnostics.fit.Comparison`), both band-limited to the orders compared;
- the share of the difference signal's energy on each pinion tooth
  (MODEL.md's numbering: the tach edge marks tooth 0 entering mesh, or the
  tooth given as the offset);
- the fit (`gearcore.diagnostics.fit.fit_record`) with a progress bar, its verdict and
  the ranking of the candidates.

"Use the fitted gearbox" hands the current parameters with the fitted fault to
``on_use``; the dashboard loads them, and its five plots show the inter-teeth
force that explains the measurement.

Every solver job goes through ``compute(fn, *args)`` (the dashboard's helper
that runs a function in a worker process) from one place, `_submit`.  The
fit's bookkeeping runs in a thread of the server; the solves it asks for are
sent to the workers from there through the event loop.  The figures are drawn by
`app.measurement_plots.MeasurementPlots`.
"""

from __future__ import annotations

import asyncio
import math

import panel as pn
import param

from gearcore.diagnostics.fit import DEFAULT_ALPHA, fault_list, fit_record, model_spectrum
from gearcore.diagnostics.measurement import FORMATS, MeasurementError, analyse_upload

from .diagnostics_view import on_doc
from .measurement_plots import MeasurementPlots
from .uploads import ChunkedUpload

__all__ = ["MeasurementView", "MAX_MEASUREMENT_BYTES"]

#: Largest measurement file taken by the dashboard. [bytes]
MAX_MEASUREMENT_BYTES = 64_000_000
#: Solver jobs the fit's stages are split into (both workers busy, progress visible).
FIT_CHUNKS = 8


class MeasurementView(pn.viewable.Viewer):
    """The Measurement tab (see the module notes).

    Parameters
    ----------
    get_params : callable() -> GearboxParams
        The dashboard's current parameters.
    compute : async callable(fn, *args)
        Runs ``fn(*args)`` in a worker process.
    on_use : callable(GearboxParams, text)
        Loads a gearbox into the dashboard's controls.
    """

    channels = param.String(default="accel=0,tach=1", label="channels", doc="Channels: accel=INDEX_OR_NAME,tach=...")
    scale = param.Number(default=1.0, label="scale to m/s²", doc="Factor from the file's unit to m/s^2.")
    rpm = param.Number(default=0.0, bounds=(0, None), label="rpm (no tach)", doc="Pinion speed without a tach [rpm]; 0: use the tach.")
    pulses_per_rev = param.Integer(default=1, bounds=(1, 10000), label="pulses per rev", doc="Tach edges per pinion revolution.")
    tach_offset_teeth = param.Number(default=0.0, label="tach offset [teeth]", doc="The tach edge marks this pinion tooth entering mesh.")

    def __init__(self, get_params, compute, on_use, **params):
        super().__init__(**params)
        self.doc = pn.state.curdoc
        self.get_params = get_params
        self.compute = compute
        self.on_use = on_use
        self.loaded = {"measurement": None, "baseline": None}  # analyse_bytes dicts
        self._files = {"measurement": None, "baseline": None}  # (name, bytes)
        self.result = None  # the FitResult
        self.fit_params = None  # the gearbox the fit was made for
        self._gens = {"measurement": 0, "baseline": 0}  # the newest load of each file
        self._busy = False
        self._build()

    # -- layout -------------------------------------------------------------
    def _build(self):
        self.plots = plots = MeasurementPlots(self.doc)
        self.upload = ChunkedUpload(on_file=lambda n, d: self._on_file("measurement", n, d),
                                    on_too_large=self._too_large, max_bytes=MAX_MEASUREMENT_BYTES,
                                    css_classes=["gc-meas-load"], height=90)
        self.upload_base = ChunkedUpload(on_file=lambda n, d: self._on_file("baseline", n, d),
                                         on_too_large=self._too_large, max_bytes=MAX_MEASUREMENT_BYTES,
                                         css_classes=["gc-meas-baseline"], height=90)
        self.fit_button = pn.widgets.Button(name="Fit the model", button_type="primary",
                                            disabled=True, css_classes=["gc-meas-fit"])
        self.fit_button.on_click(self._on_fit)
        self.use_button = pn.widgets.Button(name="Use the fitted gearbox", disabled=True,
                                            css_classes=["gc-meas-use"])
        self.use_button.on_click(self._on_use)
        self.progress = pn.indicators.Progress(value=0, max=100, active=False, visible=False,
                                               sizing_mode="stretch_width", css_classes=["gc-meas-progress"])
        self.status = pn.pane.Str("Load a measurement: " + ", ".join(sorted(FORMATS)) + ".",
                                  sizing_mode="stretch_width", css_classes=["gc-meas-status"])
        self.verdict = pn.pane.Markdown("", sizing_mode="stretch_width", css_classes=["gc-meas-verdict"])
        W = pn.widgets
        options = pn.Row(
            W.TextInput.from_param(self.param.channels, width=170),
            W.FloatInput.from_param(self.param.scale, width=110),
            W.FloatInput.from_param(self.param.rpm, width=110),
            W.IntInput.from_param(self.param.pulses_per_rev, width=110),
            W.FloatInput.from_param(self.param.tach_offset_teeth, width=130),
            css_classes=["gc-meas-options"], sizing_mode="stretch_width")
        self.param.watch(self._options_changed, ["channels", "scale", "rpm", "pulses_per_rev",
                                                 "tach_offset_teeth"])
        self._layout = pn.Column(
            pn.Row(pn.Column(pn.pane.Markdown("**Measurement** (WAV, CSV, NPZ, Parquet, UFF 58; "
                                              f"up to {MAX_MEASUREMENT_BYTES // 1_000_000} MB)"),
                             self.upload),
                   pn.Column(pn.pane.Markdown("**Baseline** (optional: the same gearbox in good "
                                              "condition)"), self.upload_base)),
            options, self.status,
            pn.pane.Bokeh(plots.fig_raw, sizing_mode="stretch_width"),
            pn.pane.Bokeh(plots.fig_avg, sizing_mode="stretch_width"),
            pn.Row(pn.pane.Bokeh(plots.fig_bar, sizing_mode="stretch_width"),
                   pn.Column(pn.Row(self.fit_button, self.use_button), self.progress, self.verdict,
                             plots.table, sizing_mode="stretch_width"),
                   sizing_mode="stretch_width"),
            sizing_mode="stretch_width")

    def __panel__(self):
        return self._layout

    # -- the one road to the workers ----------------------------------------
    async def _submit(self, fn, *args):
        return await self.compute(fn, *args)

    # -- files --------------------------------------------------------------
    def _options(self):
        return dict(channels=self.channels, scale=float(self.scale),
                    rpm=float(self.rpm) if self.rpm else None,
                    pulses_per_rev=int(self.pulses_per_rev),
                    tach_offset_teeth=float(self.tach_offset_teeth))

    def _too_large(self, name, nbytes):
        self._say(f"{name}: over the limit of {MAX_MEASUREMENT_BYTES // 1_000_000} MB; not read.")

    def _say(self, text):
        self.status.object = text

    def _on_file(self, which, name, data):
        self._files[which] = (name, data)
        self._schedule(self._load(which))

    def _options_changed(self, *events):
        if self._files["measurement"] is not None:
            self._schedule(self._load("measurement"))
        if self._files["baseline"] is not None:
            self._schedule(self._load("baseline"))

    def _schedule(self, coro):
        loop = asyncio.get_event_loop()
        loop.create_task(coro)

    async def _load(self, which):
        name, data = self._files[which]
        doc = self.doc
        self._gens[which] += 1
        gen = self._gens[which]
        on_doc(doc, self._say, f"Reading {name} ({len(data) / 1e6:.1f} MB)...")
        p = self.get_params()
        try:
            out = await self._submit(analyse_upload, name, data, int(p.z1), self._options())
        except (MeasurementError, ValueError) as exc:
            if gen == self._gens[which]:
                self.loaded[which] = None
                on_doc(doc, self._failed, which, str(exc))
            return
        except Exception as exc:  # noqa: BLE001 - a worker that died: say it, keep the page
            if gen == self._gens[which]:
                self.loaded[which] = None
                on_doc(doc, self._failed, which, f"{name}: could not be read ({type(exc).__name__}: {exc}).")
            return
        self.loaded[which] = out
        model = None
        if which == "measurement":
            try:
                model = await self._submit(model_spectrum, p.to_dict(), list(p.faults),
                                           out["average"].spectrum.size - 1)
            except Exception as exc:  # noqa: BLE001 - the model cannot be solved: show the record
                on_doc(doc, self._say, f"The model for the current parameters failed: {exc}")
        on_doc(doc, self._show, which, out, model, gen)

    def _failed(self, which, text):
        self._say(text)
        if which == "measurement":
            self.fit_button.disabled = True
            self.plots.clear()

    def _show(self, which, out, model, gen):
        if gen != self._gens[which]:
            return  # a newer load of this file is on its way
        if which == "baseline":
            self._say(self._describe(out, "Baseline"))
            return
        self._say(self._describe(out, "Measurement"))
        self.fit_button.disabled = False
        self.plots.show(out, model, lambda text: self._say(self.status.object + "\n" + text))

    @staticmethod
    def _describe(out, what):
        a = out["average"]
        speed = ("tach" if out["speed_source"] == "tach" else "--rpm, tooth numbering arbitrary")
        return (f"{what}: {out['source']}, {out['duration_s']:.2f} s at {out['fs']:g} Hz; "
                f"{a.revolutions} revolutions at {a.speed_rpm:.1f} rpm (from the {speed}; speed "
                f"drift {100 * out['speed_drift']:.2f} %); noise left in the average "
                f"{a.noise_rms:.3g} m/s² rms; FM4 {a.indicators['fm4']:.3g}, "
                f"NA4 {a.indicators['na4']:.3g}.")

    # -- the fit ------------------------------------------------------------
    async def _on_fit(self, event=None):
        if self.loaded["measurement"] is None or self._busy:
            return
        await self.run_fit()

    async def run_fit(self):
        """Fit the measurement (and baseline) with the current parameters as the known design."""
        doc = self.doc
        loop = asyncio.get_running_loop()
        p = self.get_params().copy(faults=[])
        measured = self.loaded["measurement"]["average"]
        base = None if self.loaded["baseline"] is None else self.loaded["baseline"]["average"]
        self._busy = True
        self.fit_button.disabled = True
        self.use_button.disabled = True
        self.progress.visible, self.progress.active, self.progress.value = True, True, 0
        self.verdict.object = "Fitting..."

        def map_fn(fn, jobs):
            # one job at a time: the session runner keeps one job of a page in the pool
            # and a newer job of the same tab cancels the one before it
            for job in jobs:
                yield asyncio.run_coroutine_threadsafe(self._submit(fn, *job), loop).result()

        def progress(stage, done, total):
            value = int(100 * done / max(total, 1))
            on_doc(doc, self._progress, value, stage)

        try:
            res = await asyncio.to_thread(fit_record, measured, p, base, alpha=DEFAULT_ALPHA,
                                          map_fn=map_fn, progress=progress, chunks=FIT_CHUNKS)
        except Exception as exc:  # noqa: BLE001 - bad input or solver failure: say it
            on_doc(doc, self._fit_failed, f"The fit failed: {exc}")
            return
        on_doc(doc, self._fit_done, res, p)

    def _progress(self, value, stage):
        self.progress.value = value
        self.verdict.object = f"Fitting... {stage}, {value} %"

    def _fit_failed(self, text):
        self._busy = False
        self.progress.active, self.progress.visible = False, False
        self.fit_button.disabled = self.loaded["measurement"] is None
        self.verdict.object = ""
        self._say(text)

    def _fit_done(self, res, p):
        self._busy = False
        self.result, self.fit_params = res, p
        self.progress.value, self.progress.active = 100, False
        self.fit_button.disabled = False
        self.use_button.disabled = False
        self.verdict.object = self.verdict_text(res)
        self.plots.show_ranking(res)

    @staticmethod
    def verdict_text(res):
        u = res.uncertainty
        if res.verdict == "healthy":
            head = "**Verdict: healthy.** No fault explains more than the noise left in the average."
        else:
            est = ""
            if "factor" in res.estimates:
                est = f", stiffness factor {res.estimates['factor']:.2f}"
                if math.isfinite(u.get("factor_sd", math.nan)):
                    est += f" ± {u['factor_sd']:.2g}"
            elif "depth_um" in res.estimates:
                est = f", pit depth {res.estimates['depth_um']:.1f} µm"
            head = f"**Verdict: {res.verdict}, pinion tooth {res.tooth}{est}.**"
        test = (f"Likelihood ratio {u['lr_statistic']:.4g} against {u['threshold']:.3g} (false-alarm "
                f"rate {100 * u['alpha']:g} % per record). {res.revolutions} revolutions at "
                f"{res.speed_rpm:.1f} rpm. Path: {u['path']}; certainty {u['certainty']}.")
        return head + "\n\n" + test

    def fitted_params(self):
        """The gearbox the fit was made for, with the fitted fault (MODEL.md 8)."""
        res, p = self.result, self.fit_params
        if res is None:
            return None
        if res.verdict == "healthy":
            return p.copy(faults=[])
        family = "pitted" if res.verdict == "pitted" else "cracked"
        severity = res.estimates.get("factor", res.estimates.get("depth_um", 0.0))
        return p.copy(faults=fault_list(family, res.tooth, severity, p.to_dict()))

    def _on_use(self, event=None):
        q = self.fitted_params()
        if q is None:
            return
        res = self.result
        what = "healthy" if res.tooth is None else f"{res.verdict}, tooth {res.tooth}"
        self.on_use(q, f"Loaded the fitted gearbox ({what}).")
