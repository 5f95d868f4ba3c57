"""The dashboard: one browser session's page, assembled from its rooms.

`Dashboard` is a `pn.viewable.Viewer` built once per browser session.  It holds

- the session state (`app.state.DashboardState`), which owns the session's runner
  on the server's `SolverPool` (app/pool.py) and receives every answer;
- the controls, generated from the parameter declaration (`app.controls.Controls`);
- the plots view: the five panels, their window, zoom and readouts
  (`app.plots_view.PlotsView`), the busy line and messages (`StatusBar`);
- the exports: data, plots and parameter files (`app.exports.Exports`);
- the tabs: lessons, compare, Diagnostics, Sweep, Measurement (`app.tabs.Tabs`,
  `app.compare_view.CompareView`);
- the session glue: the address (`app.session.Address`), the first solve, the count
  of open pages (`app.session`).

Data flows one way: control -> state -> runner -> worker process -> runner ->
state -> views (docs/architecture.md).  The views watch the state; nothing here
relays answers.
"""

from __future__ import annotations

import logging
import time  # noqa: F401  (the clock `Trailing` reads: tests/test_trailing.py sets it as views.time)
from functools import partial

import numpy as np
import panel as pn

from .compare_view import CompareView
from .controls import (FAULT_KINDS, Controls, GROUPS, LOG_SLIDERS, OTHER, LogSlider, TitledFloatSlider,
                       TitledIntSlider, label_of, param_widget, with_tip)
from .diagnostics_view import held
from .exports import Exports
from .plots_view import FOCUS_COLOR, PlotsView, StatusBar
from .session import (FIRST_SOLVE_MS, FULL_MESSAGE, MAX_SESSIONS, Address, Trailing, closed,
                      on_document, opened, page_scripts, serve_styles_locally, server_full)
from .state import DashboardState
from .tabs import TAB_NAMES, Tabs
from .text import safe_location
from .pool import get_pool

#: Each request and its fate, at DEBUG: shown with GEARCORE_LOG_SOLVES=1 (app_hooks.py)
log = logging.getLogger("gearcore.app")

__all__ = ["Dashboard", "GROUPS", "OTHER", "FAULT_KINDS", "LOG_SLIDERS", "param_widget",
           "label_of", "with_tip", "LogSlider", "TitledFloatSlider", "TitledIntSlider",
           "FOCUS_COLOR", "held", "serve_styles_locally", "page_scripts", "server_full",
           "FULL_MESSAGE", "MAX_SESSIONS", "Trailing"]


class Dashboard(pn.viewable.Viewer):
    """One session's page: the side tabs in `side_tabs`, plots and tabs in `main`."""

    def __init__(self, pool=None, query=None, scripts=True, **params):
        super().__init__(**params)
        self.doc = pn.state.curdoc
        self._on_doc = on_document(self.doc)
        self._first_done = False
        # the state owns the session's runner; its answers come back onto this page's
        # document (`_on_doc`)
        self.state = s = DashboardState(pool=pool or get_pool(), call_soon=self._on_doc)
        location = safe_location() if self.doc is not None else None
        self.address = Address(s, location, self.doc, self.live, self._view_now)
        url = self.address.schedule
        self.exports = Exports(s, lambda: self.plots_view.window, self._on_doc)
        self.controls = Controls(s, extra=[self.exports.files])
        self.status_bar = StatusBar(s, self.doc, self.live)
        self.plots_view = PlotsView(s, self.doc, self.live, tools=self.exports.tools, on_view=url)
        self.compare_view = CompareView(s, self.plots_view, self.doc,
                                        is_open=lambda: self.tabs.compare_open, on_view=url)
        self.tabs = Tabs(s, self.controls.column, self.plots_view, self.compare_view,
                         on_view=url, live=self.live)
        self.side_tabs = self.tabs.side_tabs
        top = pn.Column(pn.Row(self.status_bar.busy, self.plots_view.status,
                               sizing_mode="stretch_width"),
                        self.status_bar.alert, sizing_mode="stretch_width")
        self.main = pn.Column(top, self.tabs.main_tabs, sizing_mode="stretch_width")
        s.param.watch(url, ["values", "scenario", "x_unit"])
        if self.live:
            if scripts:  # (a page built once the browser is ready has them already)
                page_scripts(self.doc)
            pn.state.on_session_destroyed(self._closed)
        if query is None:
            query = {k: v[-1].decode("utf-8", "replace") if v else ""
                     for k, v in pn.state.session_args.items()}
        if self.live:
            # Bokeh-model changes made before the page has connected would be lost:
            # read the link now, solve once the page is loaded.
            s.apply_query(query, request=False)
            self._apply_link_view()
            pn.state.onload(self._first_request)
            # and if the page's "ready" event is late (hidden tabs can hold it back), solve anyway
            # once its websocket is open
            self.doc.add_timeout_callback(partial(self._first_request, True), FIRST_SOLVE_MS)
        else:
            s.apply_query(query)
            self._apply_link_view()

    # parts the tests and the page read by their old names
    runner = property(lambda self: self.state.runner)
    plots = property(lambda self: self.plots_view.plots)
    widgets = property(lambda self: self.controls.widgets)
    _drawn = property(lambda self: self.plots_view.drawn)

    def _apply_link_view(self):
        """The view a link holds (app.state.VIEW_KEYS and the pinned reference); a value
        that cannot be used is named in a message and left at its default."""
        view, problems = self.state.view, []
        if view.get("win"):
            try:
                a, b = (float(v) for v in view["win"].split(","))
                if not (np.isfinite(a) and np.isfinite(b) and a < b):
                    raise ValueError
                self.plots_view.link_window = (a, b)
            except ValueError:
                problems.append("win must be two increasing numbers 'start,end' in the time unit; "
                                "the default window is shown.")
        if view.get("clip"):
            clip = [c for c in view["clip"].split(",") if c in ("Kd1", "Ad")]
            self.plots_view.clip.value = clip
        if view.get("lesson"):
            name = view["lesson"]
            if name in self.tabs.lessons.names:
                self.tabs.lessons.show(name)
                self.tabs.side_tabs.active = 1
                if self.plots_view.link_window is not None:
                    self.plots_view.lesson_zoom = None
            else:
                problems.append(f"lesson={name[:40]!r} is not a lesson; none is shown.")
        if view.get("done"):  # the lessons' progress
            dropped = self.tabs.lessons.set_done(view["done"])
            if dropped:
                problems.append(f"done={','.join(dropped)[:40]!r}: not lessons of this page; "
                                "left out of the progress.")
        if view.get("tab"):
            if view["tab"] in TAB_NAMES:
                self.tabs.main_tabs.active = TAB_NAMES.index(view["tab"])
            else:
                problems.append(f"tab={view['tab'][:40]!r} is not known (allowed: "
                                f"{', '.join(TAB_NAMES)}).")
        if problems:
            text = " ".join(problems)
            msg = self.state.message
            self.state._say(f"{msg} {text}".strip(), "warning")
        if self.state.link_reference is not None:
            p, scenario = self.state.link_reference
            self.state.link_reference = None
            if self.live:
                self.state.pin_params(p, scenario)

    @property
    def live(self):
        """True in a browser session (timers and next-tick callbacks exist); False in tests
        that build the page without a server, where everything happens at once."""
        return self.doc is not None and self.doc.session_context is not None

    def _connected(self):
        """True once a browser's websocket has opened this session (not for a bare GET)."""
        session = getattr(self.doc.session_context, "_session", None)
        return bool(pn.state._connected.get(self.doc)) or (
            session is not None and session.connection_count > 0)

    def _first_request(self, timer=False):
        """The first solve, and the page counted as open (`server_full`): when the page
        is ready, or FIRST_SOLVE_MS after it was built if its websocket is open by then.
        A bare HTTP GET builds a page that never connects: it solves nothing, counts for
        nothing, and is dropped after the server's unused-session lifetime."""
        if self._first_done:
            return
        if timer and not self._connected():
            self.doc.add_timeout_callback(partial(self._first_request, True), FIRST_SOLVE_MS)
            return
        self._first_done = True
        opened(self)
        self.state.request()

    def _closed(self, session_context):
        # the runner frees its slot and, a moment later, hands the memory of closed pages
        # back to the system (app.memory.release_memory)
        self.state.close()
        closed(self)

    def _view_now(self):
        """What the address holds of the view (app.state.VIEW_KEYS), from the rooms."""
        v = {"win": None, "clip": None}
        window = self.plots_view.window
        if window is not None:
            v["win"] = f"{window[0]:.6g},{window[1]:.6g}"
        clip = self.plots_view.clip.value
        if clip:
            v["clip"] = ",".join(clip)
        v.update(self.tabs.view())
        v.update(self.compare_view.view())
        return v

    def __panel__(self):
        return pn.Row(pn.Column(self.side_tabs, width=380), self.main, sizing_mode="stretch_width")
