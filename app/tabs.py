"""The tabs of a page: the lessons beside the controls; beside the five panels the
compare, Diagnostics, Sweep and Measurement tabs, each built when first opened (most
pages never open them, and their figures would add to every page's build).

Every tab's work goes through the session's one runner (`state.runner.run_job`:
counted, time-limited, cancelled by a newer job of the same tab or the page closing).
"""

from __future__ import annotations

import panel as pn

from .diagnostics_view import DiagnosticsView
from .lessons_view import LessonsView
from .measurement_view import MeasurementView
from .sweep_view import SweepView

__all__ = ["Tabs", "TAB_NAMES", "TAB_PLOTS", "TAB_COMPARE", "TAB_DIAGNOSTICS", "TAB_SWEEP",
           "TAB_MEASUREMENT"]

#: Positions of the main area's tabs.
TAB_PLOTS, TAB_COMPARE, TAB_DIAGNOSTICS, TAB_SWEEP, TAB_MEASUREMENT = 0, 1, 2, 3, 4
TAB_NAMES = ("plots", "compare", "diagnostics", "sweep", "measurement")


class Tabs:
    """The side tabs (`side_tabs`: controls, lessons) and the main tabs (`main_tabs`).

    Parameters
    ----------
    state : app.state.DashboardState
    controls : the controls' column
    plots_view : app.plots_view.PlotsView
    compare_view : app.compare_view.CompareView
    on_view : callable
        Called when what the address holds of the tabs changes.
    live : bool
        A browser session (a lesson's reference is solved only there).
    """

    def __init__(self, state, controls, plots_view, compare_view, on_view, live):
        self.state, self.plots_view, self.compare_view = state, plots_view, compare_view
        self.live = live
        self.lessons = LessonsView(state, on_focus=self._outline, on_pin=self._lesson_pin,
                                   width=350, height=300)
        self.lessons.param.watch(self._lesson_loaded, "generation")
        self.lessons.param.watch(on_view, ["active", "lesson", "done"])
        self.diagnostics = self.sweep = self.measurement = None
        self._diag_slot = pn.Column(sizing_mode="stretch_width", margin=0)
        self._sweep_slot = pn.Column(sizing_mode="stretch_width", margin=0)
        self._meas_slot = pn.Column(sizing_mode="stretch_width", margin=0)
        self._diag_of = None  # the parameters the Diagnostics tab shows
        self.side_tabs = pn.Tabs(("Controls", controls), ("Lessons", self.lessons),
                                 dynamic=True, sizing_mode="stretch_width", css_classes=["gc-side-tabs"])
        self.main_tabs = pn.Tabs(("Force and acceleration", plots_view.plots_tab),
                                 ("Compare (overlay)", compare_view.slot),
                                 ("Diagnostics", self._diag_slot), ("Sweep", self._sweep_slot),
                                 ("Measurement", self._meas_slot),
                                 dynamic=True, sizing_mode="stretch_width", css_classes=["gc-main-tabs"])
        self._on_view = on_view
        self.main_tabs.param.watch(self._on_tab, "active")
        self.side_tabs.param.watch(on_view, "active")
        state.param.watch(self._on_run, ["run"])

    @property
    def compare_open(self):
        return self.main_tabs.active == TAB_COMPARE

    def view(self):
        """What the address holds of the tabs: the open tab, the lesson step and progress."""
        v = {"tab": None, "lesson": None}
        if self.main_tabs.active != TAB_PLOTS:
            v["tab"] = TAB_NAMES[self.main_tabs.active]
        if self.lessons.active:
            v["lesson"] = self.lessons.lesson
        v["done"] = ",".join(self.lessons.done) or None
        return v

    async def _compute(self, fn, *args, lane=None):
        """Run ``fn(*args)`` in a solver worker process as this session's job (the one
        entry of the tabs' work; `SessionRunner.run_job`)."""
        return await self.state.runner.run_job(fn, *args, lane=lane)

    def _on_run(self, event):
        if self.main_tabs.active == TAB_DIAGNOSTICS:
            self._on_tab()

    def _on_tab(self, event=None):
        tab = self.main_tabs.active
        p = self.state.params
        if event is not None:
            self._on_view()
        if tab == TAB_COMPARE:
            self.compare_view.open()
        if tab == TAB_DIAGNOSTICS and self.diagnostics is None:
            self.diagnostics = DiagnosticsView(p, compute=self._compute, auto=False)
            self._diag_slot.objects = [self.diagnostics]
        if tab == TAB_SWEEP and self.sweep is None:
            self.sweep = SweepView(source=p, compute=self._compute)
            self._sweep_slot.objects = [self.sweep]
        if tab == TAB_DIAGNOSTICS:
            key = p.to_json()
            if key != self._diag_of:
                self._diag_of = key
                self.diagnostics.show(p)
        elif tab == TAB_SWEEP:
            self.sweep.show(p)
        elif tab == TAB_MEASUREMENT:
            self._open_measurement()

    # -- the Measurement tab (app/measurement_view.py) -------------------------
    def _open_measurement(self):
        if self.measurement is None:
            self.measurement = MeasurementView(get_params=lambda: self.state.params,
                                               compute=self._compute, on_use=self._use_fitted)
            self._meas_slot.objects = [self.measurement]

    def _use_fitted(self, p, text):
        """Load the fitted gearbox into the controls; the five plots follow."""
        self.state.replace_params(p, why=text)
        self.main_tabs.active = TAB_PLOTS

    # -- lessons: outline the plot that matters, zoom to the step's window --------
    def _outline(self, signal):
        self.plots_view.outline(signal)
        if signal is not None and self.main_tabs.active != TAB_PLOTS:
            self.main_tabs.active = TAB_PLOTS

    def _lesson_pin(self, p, scenario):
        """A lesson's second run (the paper's grey curve): solved and pinned; None unpins."""
        if p is None:
            self.state.reference = None
        elif self.live:
            self.state.pin_params(p, scenario)

    def _lesson_loaded(self, event):
        w = self.lessons.window
        self.plots_view.lesson_zoom = (self.lessons.generation, w) if w is not None else None
        if w is not None and self.state.x_unit != w[2]:
            self.state.x_unit = w[2]
