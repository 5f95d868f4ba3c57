"""The Measurement tab's figures: the record, its synchronous average beside the model's,
the energy per tooth, and the fit's ranking of the candidates.

`MeasurementPlots` holds the Bokeh figures and their sources (named ``meas_raw``,
``meas_edges``, ``meas_avg``, ``meas_teeth``, ``meas_rank`` on the page) and draws
what `app.measurement_view.MeasurementView` hands it; `compared_averages` is the
band-limited comparison the average figure shows.
"""

from __future__ import annotations

import numpy as np
from bokeh.models import ColumnDataSource, DataTable, NumberFormatter, TableColumn
from bokeh.plotting import figure

from gearcore.diagnostics.fit import Comparison, FitError

from .diagnostics_view import held

__all__ = ["MeasurementPlots", "compared_averages"]


def compared_averages(a, model):
    """The measured average and the model's through the path estimated from it, both
    band-limited to the orders compared: ``(measured, model_x)`` on the average's samples.
    [m/s²]  Raises `gearcore.diagnostics.fit.FitError` when the two cannot be compared."""
    M = a.x.size
    comp = Comparison.build(a, model)
    n = comp.n_max
    pred = np.zeros(M // 2 + 1, complex)
    pred[:n + 1] = comp.predict(model)
    model_x = np.fft.irfft(pred * M, n=M)
    meas = np.zeros(M // 2 + 1, complex)
    meas[:n + 1] = a.spectrum[:n + 1]
    return np.fft.irfft(meas * M, n=M), model_x


class MeasurementPlots:
    """The figures of the Measurement tab (`fig_raw`, `fig_avg`, `fig_bar`, `table`).

    Parameters
    ----------
    doc : bokeh Document or None
        The page's document: its sources change together (`held`).
    """

    def __init__(self, doc):
        self.doc = doc
        tools = "pan,wheel_zoom,box_zoom,reset,save"
        self.raw_src = ColumnDataSource({"t": [], "x": []}, name="meas_raw")
        self.edge_src = ColumnDataSource({"t": [], "y0": [], "y1": []}, name="meas_edges")
        self.fig_raw = figure(height=220, sizing_mode="stretch_width", tools=tools,
                              title="Recorded housing acceleration and the tach's revolution marks",
                              x_axis_label="time [s]", y_axis_label="acceleration [m/s²]")
        self.fig_raw.line("t", "x", source=self.raw_src, color="#1f77b4", line_width=1)
        self.fig_raw.segment("t", "y0", "t", "y1", source=self.edge_src, color="#d62728",
                             line_width=1, line_alpha=0.7, legend_label="revolution mark (tooth 0)")
        self.fig_raw.legend.location = "top_right"
        self.avg_src = ColumnDataSource({"teeth": [], "measured": [], "model": []}, name="meas_avg")
        self.fig_avg = figure(height=260, sizing_mode="stretch_width", tools=tools,
                              title="Synchronous average: measured, and the model for the current "
                                    "parameters through the estimated path",
                              x_axis_label="pinion angle [tooth pitches; tooth k meshes from k]",
                              y_axis_label="acceleration [m/s²]")
        self.fig_avg.line("teeth", "measured", source=self.avg_src, color="#1f77b4",
                          legend_label="measured average")
        self.fig_avg.line("teeth", "model", source=self.avg_src, color="#ff7f0e", line_dash="dashed",
                          legend_label="model through the path")
        self.fig_avg.legend.location = "top_right"
        self.bar_src = ColumnDataSource({"tooth": [], "share": []}, name="meas_teeth")
        self.fig_bar = figure(height=220, sizing_mode="stretch_width", tools="save,reset",
                              title="Energy of the difference signal per pinion tooth",
                              x_axis_label="pinion tooth (MODEL.md numbering)",
                              y_axis_label="share of the energy [%]")
        self.fig_bar.vbar(x="tooth", top="share", source=self.bar_src, width=0.8, color="#2ca02c")
        self.rank_src = ColumnDataSource({"kind": [], "tooth": [], "score": []}, name="meas_rank")
        self.table = DataTable(source=self.rank_src, height=240, sizing_mode="stretch_width",
                               index_position=None, columns=[
                                   TableColumn(field="kind", title="fault"),
                                   TableColumn(field="tooth", title="tooth"),
                                   TableColumn(field="score", title="chi-square explained",
                                               formatter=NumberFormatter(format="0.0"))])

    def clear(self):
        """Nothing drawn (the record could not be read)."""
        with held(self.doc):
            for src in (self.raw_src, self.edge_src, self.avg_src, self.bar_src):
                src.data = {k: [] for k in src.data}

    def show(self, out, model, say):
        """Draw an analysed record (`gearcore.diagnostics.measurement.analyse_upload`'s dict) and the
        model's spectrum (or None); ``say(text)`` tells why the model cannot be compared."""
        a = out["average"]
        lo, hi = float(np.min(out["raw_x"])), float(np.max(out["raw_x"]))
        with held(self.doc):
            self.raw_src.data = {"t": out["raw_t"], "x": out["raw_x"]}
            self.edge_src.data = {"t": out["edges"], "y0": np.full(len(out["edges"]), lo),
                                  "y1": np.full(len(out["edges"]), hi)}
            M = a.x.size
            teeth = np.arange(M) * a.z1 / M
            measured = a.x
            model_x = np.full(M, np.nan)
            if model is not None:
                try:
                    measured, model_x = compared_averages(a, model)
                except FitError as exc:
                    say(f"The model cannot be compared: {exc}")
            self.avg_src.data = {"teeth": teeth, "measured": measured, "model": model_x}
            self.bar_src.data = {"tooth": np.arange(a.z1), "share": 100 * a.tooth_energy}

    def show_ranking(self, res):
        """The fit's best candidates (a `gearcore.diagnostics.fit.FitResult`), twelve at most."""
        with held(self.doc):
            top = res.ranking[:12]
            self.rank_src.data = {"kind": [r["kind"] for r in top],
                                  "tooth": [r["tooth"] for r in top],
                                  "score": [r["score"] for r in top]}
