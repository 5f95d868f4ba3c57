"""What a page hands out and takes in as files: the run's data (CSV, NPZ: the whole
record or the window shown), the five plots as a PNG, the parameters as JSON, and
a parameter file loaded into the session state.

The data files are written from the shown run itself (a `gearcore.Result`,
`app.state.Run`), in a thread: a full run's CSV takes a second or two.
"""

from __future__ import annotations

import asyncio
import io
import os
import tempfile
import threading

import numpy as np
import panel as pn

import gearcore
from gearcore.model.params import MAX_PARAMS_FILE_BYTES
from gearcore.plotting.export import render_png
from gearcore.plotting.frames import x_scale

from .uploads import ChunkedUpload

__all__ = ["Exports"]

_PNG_LOCK = threading.Lock()


class Exports:
    """The download buttons (`tools`: above the plots) and the parameter files card (`files`).

    Parameters
    ----------
    state : app.state.DashboardState
    shown_window : callable
        The x window shown now (in the time unit shown), or None.
    on_doc : callable
        ``on_doc(fn, *args)`` runs ``fn(*args)`` on the session (from a thread).
    """

    def __init__(self, state, shown_window, on_doc):
        self.state, self.shown_window, self.on_doc = state, shown_window, on_doc
        self.dl_range = pn.widgets.RadioButtonGroup(
            options={"whole record": "whole", "window shown": "window"}, value="whole",
            button_style="outline", css_classes=["gc-dl-range"], width=210,
            description="What the CSV and NPZ files hold: every sample of the run, or the "
                        "samples of the window shown.")
        self.dl_csv = pn.widgets.FileDownload(callback=self._csv_file, filename="gearcore_run.csv",
                                              label="Data (CSV)", width=100, disabled=True,
                                              css_classes=["gc-dl-csv"])
        self.dl_npz = pn.widgets.FileDownload(callback=self._npz_file, filename="gearcore_run.npz",
                                              label="Data (NPZ)", width=100, disabled=True,
                                              css_classes=["gc-dl-npz"])
        self.dl_png = pn.widgets.FileDownload(callback=self._png_file, filename="gearcore_plots.png",
                                              label="Plots (PNG)", width=100, disabled=True,
                                              css_classes=["gc-dl-png"])
        self.tools = (self.dl_range, self.dl_png, self.dl_csv, self.dl_npz)
        # in chunks, refused in the browser over the limit: a big file cannot close the page
        self.file_in = ChunkedUpload(on_file=self._on_file, on_too_large=self._file_too_large,
                                     max_bytes=MAX_PARAMS_FILE_BYTES, css_classes=["gc-load"],
                                     sizing_mode="stretch_width")
        self.dl_json = pn.widgets.FileDownload(callback=self._params_file, filename="gearcore_params.json",
                                               label="Parameters (JSON)", button_type="default", css_classes=["gc-dl-json"],
                                               sizing_mode="stretch_width")
        self.files = pn.Card(
            pn.pane.Markdown("**Load parameters** (a JSON file as written by *Parameters (JSON)* or "
                             "read by `gearcore simulate --params`)", margin=(0, 5)),
            self.file_in, self.dl_json,
            title="Parameter files", collapsed=False, sizing_mode="stretch_width", margin=(2, 0))
        state.param.watch(self._on_run, ["run"])

    def _on_run(self, event):
        for w in (self.dl_csv, self.dl_npz, self.dl_png):
            w.disabled = self.state.run is None

    def _on_file(self, name, data):
        self.state.load_json(data, name or "parameters")

    def _file_too_large(self, name, nbytes):
        self.state._say(f"'{name}' is over {MAX_PARAMS_FILE_BYTES} bytes; a parameter file may "
                        f"have at most {MAX_PARAMS_FILE_BYTES} bytes. Nothing was changed.",
                        "warning")

    def _params_file(self):
        return io.StringIO(self.state.params_json())

    def _result(self, window=None):
        """The shown run as a gearcore.Result; only the samples inside `window` (in the
        time unit shown) if given, with meta["window_s"] the window in seconds."""
        run = self.state.run
        if window is None:
            return run
        scale = x_scale(run.meta, self.state.x_unit)
        t = np.asarray(run.t)
        keep = (t * scale >= window[0]) & (t * scale <= window[1])
        meta = {**run.meta, "window_s": [window[0] / scale, window[1] / scale]}
        return gearcore.Result({k: v[keep] for k, v in run.signals.items()}, meta, run.params)

    def window(self):
        """The window the files hold: None for the whole record."""
        if self.dl_range.value == "window":
            return self.shown_window()
        return None

    def _dl_name(self, ext):
        part = "_window" if self.window() is not None else ""
        return f"gearcore_{self.state.run.scenario}{part}.{ext}"

    async def _csv_file(self):
        # written in a thread: a full run's CSV takes a second or two, other sessions go on
        self.dl_csv.filename = self._dl_name("csv")
        return await asyncio.to_thread(self._write, "to_csv", self.window())

    async def _npz_file(self):
        self.dl_npz.filename = self._dl_name("npz")
        return await asyncio.to_thread(self._write, "to_npz", self.window())

    def _write(self, method, window=None):
        buf = io.BytesIO()
        getattr(self._result(window), method)(buf)
        buf.seek(0)
        return buf

    async def _png_file(self):
        run = self.state.run
        ref = self.state.reference
        window = self.shown_window()
        x_unit = self.state.x_unit
        self.state._say("Rendering the PNG of the five plots…", "info")
        fd, path = tempfile.mkstemp(suffix=".png", prefix="gearcore_")
        os.close(fd)

        def render():
            with _PNG_LOCK:
                render_png(run.as_mapping(), path, x_unit=x_unit, window=window,
                           reference=ref.as_mapping() if ref is not None else None)
            with open(path, "rb") as fh:
                return fh.read()

        try:
            data = await asyncio.to_thread(render)
        except Exception as exc:
            self.on_doc(self.state._say, f"The PNG could not be made: {exc}", "warning")
            raise
        finally:
            try:
                os.unlink(path)
            except OSError:
                pass
        self.on_doc(self.state._clear_message_if, "info")
        return io.BytesIO(data)
