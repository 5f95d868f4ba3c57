"""The Sweep tab: the curves of a sweep table.

`SweepView` shows any sweep table (`gearcore.studies.sweep.sweep`, a Parquet file
written by ``gearcore sweep``) as curves: one column on x, one or more on y,
one curve per value of a grouping column.  Two named sweeps run from the tab
for the current gearbox (`show` takes a Result, the state's Run, parameters
or a dict):

- **resonance curve**: peak K_d against the resonance ratio N over a speed
  sweep, with ISO 6336-1 K_v (method B) beside it;
- **fig. 5**: peak K_d against the error e for the error modes (0.1; e; 0),
  (0.5; e; 0) and (0.5; -e; 0);
- **likeness against C_s**: |r(K_d, Δa)| and |r(K_d, Δv)| of steady runs for C_s
  from 0 to 1e5, on a log axis of its own, the least likeness marked beside its
  estimate 2 pi f_n I_1p (`gearcore.studies.render.coupling_damping_figure`).

Each is a few dozen steady runs; in the dashboard they run in a solver worker
process (``compute``; the jobs live in `app.jobs`), elsewhere in this process.  The figure is built once;
updates replace the ColumnDataSource data in one batch (`held`).
"""

from __future__ import annotations

import asyncio

import numpy as np
import panel as pn
import param
from bokeh.models import ColumnDataSource
from bokeh.palettes import Category10_10
from bokeh.plotting import figure

import gearcore
from gearcore.studies.render import coupling_damping_figure
from gearcore.studies.table import read_table

from .diagnostics_view import held, on_doc, params_of
from .jobs import fig5_job, likeness_job, resonance_job  # run in the workers: no panel there
from .text import plain
from .uploads import ChunkedUpload, read_table_checked

__all__ = ["MAX_SWEEP_FILE_BYTES", "SweepView", "resonance_job", "fig5_job", "likeness_job"]

#: Largest sweep file the tab takes [bytes]: about 25,000 sweep runs or 1,000 dataset
#: examples (with their averaged signals).  Its table, unpacked, takes a few times as
#: much memory on the server, per session that uploads one.
MAX_SWEEP_FILE_BYTES = 10_000_000


#: Columns of a sweep table that are results, not inputs (besides the indicators' *_min,
#: *_max, *_rms).
RESULT_COLUMNS = {"point", "N", "f_mesh", "f_n", "n_op_rpm", "steps", "N_iso", "K_v"}


def varied_column(cols, numeric):
    """The column a sweep table varies: its first parameter column with more than one value.

    A parameter column is one named like a model parameter (``gearcore sweep`` writes the
    swept parameters beside the point number and the seed); failing that, the first
    numeric input column that varies; failing that, the first numeric column.
    """
    names = set(gearcore.GearboxParams.names())

    def varies(n):
        return len(set(cols[n].tolist())) > 1

    inputs = [n for n in numeric if n not in RESULT_COLUMNS
              and not n.endswith(("_min", "_max", "_rms"))]
    for pool in ([n for n in inputs if n in names], inputs):
        for n in pool:
            if varies(n):
                return n
    return numeric[0] if numeric else None


def _columns(table):
    return {name: np.asarray(table.column(name).to_numpy(zero_copy_only=False))
            for name in table.column_names}


class SweepView(pn.viewable.Viewer):
    """Curves of a sweep table; the resonance curve and fig. 5 on demand."""

    x = param.Selector(default=None, objects=[], doc="Column on the x axis.")
    y = param.ListSelector(default=[], objects=[], doc="Columns on the y axis.")
    group = param.Selector(default="(none)", objects=["(none)"], doc="One curve per value of.")
    message = param.String(default="")

    def __init__(self, table=None, source=None, compute=None, **params):
        """`compute`: ``await compute(fn, *args)`` runs ``fn(*args)`` in a worker process;
        without it the named sweeps run in place."""
        super().__init__(**params)
        self._p = params_of(source)
        self._compute = compute
        self._gen = 0
        self._cols = {}
        self._build()
        if table is not None:
            self.set_table(table)

    # -- public --------------------------------------------------------------
    def show(self, source):
        """Use the parameters of `source` for the named sweeps."""
        self._p = params_of(source)

    def set_table(self, table, x=None, y=None, group=None):
        """Show a `pyarrow.Table` (or a Parquet path)."""
        if isinstance(table, (str, bytes)) or hasattr(table, "__fspath__"):
            table = read_table(table)
        self._cols = _columns(table)
        numeric = [n for n, v in self._cols.items() if v.dtype.kind in "fi" and n != "point"]
        groups = ["(none)"] + [n for n in self._cols if n not in ("point_id", "params", "status")
                               and len(set(self._cols[n].tolist())) <= 12]
        x = x if x in numeric else varied_column(self._cols, numeric)
        want = [c for c in (y or ["Kd_max"]) if c in numeric and c != x]
        # The choices first, then the values, each change on its own: set together in one
        # batch, the X selector took the new choices after the new value and fell back to
        # the first choice for the plot (a resonance curve drawn against `seed`, while
        # the selector showed N).
        self._drawing = False
        self.param.x.objects = numeric
        self.param.y.objects = numeric
        self.param.group.objects = groups
        self.x = x
        self.y = want or [c for c in numeric if c != x][:1]
        self.group = group if group in groups else "(none)"
        self._drawing = True
        self._draw()
        self._draw_likeness()

    def _draw_likeness(self):
        c = self._cols
        if not {"C_s", "r_Kd_Da", "r_Kd_Dv", "least_C_s", "estimate_C_s"} <= set(c):
            self._likeness.visible = False
            self._generic.visible = True
            return
        self._generic.visible = False  # the same curves on a linear axis: the log one only
        curve = {"C_s": c["C_s"], "r_Kd_Da": c["r_Kd_Da"], "r_Kd_Dv": c["r_Kd_Dv"],
                 "least": float(c["least_C_s"][0]), "estimate": float(c["estimate_C_s"][0])}
        fig = coupling_damping_figure(curve, width=900, height=340)
        fig.sizing_mode = "stretch_width"
        self._likeness.objects = [pn.pane.Bokeh(fig, sizing_mode="stretch_width")]
        self._likeness.visible = True

    def run_resonance(self, event=None):
        """Peak K_d and ISO K_v against N for the current gearbox with a softer mesh."""
        return self._run(resonance_job, x="N", y=["Kd_max", "K_v"])

    def run_likeness(self, event=None):
        """r(K_d, Δa) and r(K_d, Δv) against the coupling damping C_s, 0 to 1e5."""
        return self._run(likeness_job, x="C_s", y=["r_Kd_Da", "r_Kd_Dv"])

    def run_fig5(self, event=None):
        """Peak K_d against e for the three error modes of the paper's fig. 5."""
        return self._run(fig5_job, x="e_um", y=["Kd_max"], group="mode")

    # -- building ------------------------------------------------------------
    def _run(self, job, **view):
        self._gen += 1
        if self._compute is None:
            self._status.object = "*Running...*"
            try:
                table = job(self._p.to_dict())
            except (ValueError, gearcore.SimulationError) as exc:
                self._failed(exc)
                return
            self._done(table, view)
        else:
            return asyncio.get_event_loop().create_task(
                self._run_elsewhere(self._gen, job, view, pn.state.curdoc))

    async def _run_elsewhere(self, gen, job, view, doc):
        self._status.object = "*Running in a worker process...*"
        try:
            table = await self._compute(job, self._p.to_dict())
        except (ValueError, gearcore.SimulationError) as exc:
            on_doc(doc, self._answer, gen, self._failed, exc)
            return
        except Exception as exc:  # noqa: BLE001 - a crashed worker: say so, keep the page
            on_doc(doc, self._answer, gen, self._failed,
                   f"the worker failed ({type(exc).__name__}); try again")
            return
        on_doc(doc, self._answer, gen, self._done, table, view)

    def _answer(self, gen, fn, *args):
        if gen == self._gen:  # an older answer than the newest request is dropped
            fn(*args)

    def _failed(self, exc):
        self.message = str(exc)
        self._status.object = f"**Sweep failed:** {plain(exc)}"

    def _done(self, table, view):
        self.message = ""
        self.table = table
        self.set_table(table, **view)
        bad = sum(s != "ok" for s in self._cols.get("status", []))
        self._status.object = f"{len(self._cols.get('point', []))} runs" + (
            f", {bad} not ok (speed or parameters out of range)" if bad else "")

    def _build(self):
        self.src = ColumnDataSource({"xs": [], "ys": [], "color": [], "label": []})
        self.fig = figure(height=380, sizing_mode="stretch_width", title="Sweep",
                          tools="pan,wheel_zoom,box_zoom,reset,hover",
                          tooltips=[("curve", "@label"), ("x", "$x{0.000}"), ("y", "$y{0.000}")])
        self.fig.multi_line("xs", "ys", source=self.src, color="color", line_width=2,
                            legend_field="label")
        self.fig.legend.location = "top_left"
        self._upload = ChunkedUpload(on_file=self._on_upload, on_too_large=self._too_large,
                                     max_bytes=MAX_SWEEP_FILE_BYTES, css_classes=["gc-sweep-load"])
        b1 = pn.widgets.Button(label="Resonance curve (K_d and ISO K_v against N)")
        b1.on_click(self.run_resonance)
        b2 = pn.widgets.Button(label="Fig. 5 (K_d against e)")
        b2.on_click(self.run_fig5)
        b3 = pn.widgets.Button(label="Likeness against C_s (r of K_d with Δa and Δv)")
        b3.on_click(self.run_likeness)
        # the likeness curve on its own log axis (C_s from 0 to 1e5), shown for its table
        self._likeness = pn.Column(sizing_mode="stretch_width", visible=False)
        self._generic = pn.Column(pn.pane.Bokeh(self.fig, sizing_mode="stretch_width"),
                                  sizing_mode="stretch_width")
        controls = pn.Param(self.param, parameters=["x", "y", "group"], show_name=False,
                            widgets={"y": pn.widgets.MultiChoice}, default_layout=pn.Row)
        self._status = pn.pane.Markdown("", sizing_mode="stretch_width",
                                        css_classes=["gc-sweep-status"])
        self._layout = pn.Column(pn.Row(b1, b2, b3, pn.pane.Markdown("or a sweep file:"),
                                        self._upload),
                                 controls, self._status, self._likeness, self._generic,
                                 sizing_mode="stretch_width")

    def _on_upload(self, name, data):
        """Read an uploaded sweep file: sized from its metadata first, read in a thread
        (`app.uploads.read_table_checked`), shown on the page's next tick."""
        try:
            loop = asyncio.get_running_loop()
        except RuntimeError:  # outside a server (tests): read in place
            self._uploaded(name, data, None)
            return
        self._status.object = f"*Reading* {plain(name)}..."
        doc = pn.state.curdoc

        async def read():
            try:
                table = await asyncio.to_thread(read_table_checked, data)
            except Exception as exc:  # noqa: BLE001 - the message is shown
                on_doc(doc, self._uploaded, name, None, exc)
                return
            on_doc(doc, self._uploaded, name, None, None, table)

        loop.create_task(read())

    def _uploaded(self, name, data, error=None, table=None):
        try:
            if error is not None:
                raise error
            self.set_table(read_table_checked(data) if table is None else table)
            self._status.object = f"{plain(name)}: {len(self._cols.get('point', []))} rows"
        except Exception as exc:  # a file that is not a sweep table
            self._status.object = f"**Not a sweep table:** {plain(exc)}"

    def _too_large(self, name, nbytes):
        self._status.object = (f"**Not loaded:** '{plain(name)}' is over {MAX_SWEEP_FILE_BYTES} "
                               f"bytes; a sweep file may have at most {MAX_SWEEP_FILE_BYTES} bytes.")

    @param.depends("x", "y", "group", watch=True)
    def _draw(self):
        if not getattr(self, "_drawing", True):
            return  # set_table draws once its choices and values are all in place
        c = self._cols
        if not c or self.x not in c:
            self.src.data = {"xs": [], "ys": [], "color": [], "label": []}
            return
        ok = c["status"] == "ok" if "status" in c else np.ones(len(c[self.x]), bool)
        groups = [None] if self.group == "(none)" else sorted(set(c[self.group][ok].tolist()),
                                                              key=str)
        xs, ys, colors, labels = [], [], [], []
        k = 0
        for yname in self.y:
            for g in groups:
                sel = ok if g is None else ok & (c[self.group] == g)
                order = np.argsort(c[self.x][sel], kind="stable")
                xs.append(c[self.x][sel][order].astype(float))
                ys.append(c[yname][sel][order].astype(float))
                colors.append(Category10_10[k % 10])
                labels.append(yname if g is None else f"{yname}, {self.group} = {g}")
                k += 1
        with held():
            self.src.data = {"xs": xs, "ys": ys, "color": colors, "label": labels}
            self.fig.xaxis.axis_label = self.x
            self.fig.yaxis.axis_label = ", ".join(self.y)

    def __panel__(self):
        return self._layout
