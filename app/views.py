"""The dashboard's views: controls, the five panels, status, comparing, exports.

`Dashboard` is a `pn.viewable.Viewer` built once per browser session.  It owns
a `DashboardState` (app/state.py), a `SessionRunner` on the server's
`SolverPool` (app/pool.py) and a `gearcore.plotting.PanelSet` (the Bokeh
figures, built once; every update only replaces ColumnDataSource data, in one
batch: `held`).

Data flows one way: widget -> state -> runner -> worker process -> runner ->
state -> views.

The page: in the sidebar, the controls and (a second tab) the lessons through
the paper's figures (app/lessons_view.py); in the main area, the five panels,
the Diagnostics tab (app/diagnostics_view.py) and the Sweep tab
(app/sweep_view.py).  Tabs are rendered only while shown, which keeps the page
light; the Diagnostics and Sweep work runs in the solver's worker processes.
"""

from __future__ import annotations

import asyncio
import io
import logging
import os
import tempfile
import threading
import time
from functools import partial

import numpy as np
import panel as pn
import param

import gearcore
from gearcore import GearboxParams
from gearcore.params import MAX_PARAMS_FILE_BYTES
from gearcore.plotting import (COMPARE_NORMALISATION, PANELS, WINDOWS, CompareSet, PanelSet,
                               compare_frame, default_window, frame, render_png, x_scale)

from .diagnostics_view import DiagnosticsView, held
from .lessons_view import LessonsView
from .state import RESONANCE_BAND, DashboardState, Run
from .text import plain, safe_location
from .sweep_view import SweepView
from .measurement_view import MeasurementView
from .uploads import ChunkedUpload
from .pool import get_pool
from .runner import BUSY_MESSAGE, JobCancelled, SessionRunner

#: Each request and its fate, at DEBUG: shown with GEARCORE_LOG_SOLVES=1 (app_hooks.py)
log = logging.getLogger("gearcore.app")

__all__ = ["Dashboard", "GROUPS", "param_widget", "label_of", "FOCUS_COLOR", "held",
           "serve_styles_locally", "page_scripts"]

#: Outline of the plot a lesson points at.
FOCUS_COLOR = "#e67e22"

#: Control groups: title -> parameter names (faults and the motor speed have their own widgets).
GROUPS = {
    "Coupling": ["C_s"],
    "Error mode (a; e; r)": ["a_e", "e1_um", "r", "seed"],
    "Backlash": ["l_um"],
    "Tooth stiffness": ["C", "g", "a_k", "b_k", "c_k"],
    "Operation": ["n_sync_rpm", "load_factor", "mu"],
}
_IN_GROUPS = {n for names in GROUPS.values() for n in names} | {"faults"}
OTHER = [n for n in GearboxParams.names() if n not in _IN_GROUPS]

FAULT_KINDS = {"none": "none", "cracked (reduced stiffness)": "stiffness", "broken": "broken",
               "pitted": "pitting"}
_PNG_LOCK = threading.Lock()
_BUSY_CSS = """
.gc-spin { display: inline-block; width: 12px; height: 12px; border: 2px solid #1f4e9c;
  border-right-color: transparent; border-radius: 50%; animation: gc-rot 0.8s linear infinite;
  vertical-align: -2px; }
@keyframes gc-rot { to { transform: rotate(360deg); } }
.gc-idle { color: #1e8449; }
.gc-bar { width: 140px; height: 6px; background: #dde3ee; margin-top: 3px; }
.gc-bar > div { height: 6px; background: #1f4e9c; }
"""
URL_DEBOUNCE_MS = 400
#: Run in the page once it is ready: three changes to how Bokeh draws, each of which
#: forced the (software-rendered) browser to recompute the styles of the whole page
#: several times per redraw of the five panels.
#:
#: - Bokeh looks up CSS variables (``--bk-fill-color`` and the like) for every fill,
#:   line and text it paints, with getComputedStyle.  No stylesheet of this page (nor of
#:   Panel or Bokeh) sets such variables, so the lookup always answers "" and is turned
#:   off; colours come from the figures.
#: - The plots' base font size (another getComputedStyle, read for every text) is read
#:   once per plot: the page's font size never changes, the plots' texts are sized in px.
#: - Every plot element rewrites its position stylesheet on every redraw, and a
#:   rewritten stylesheet makes the next text drawn on a canvas recompute the page's
#:   styles: the same text is not written again, and a line's (empty) element is not
#:   moved to its data's bounding box, which changes with every answer.
#:
#: Each change is tried on its own: should a later Bokeh name its internals otherwise,
#: the page draws as Bokeh does, only slower.
CSS_LOOKUP_OFF = """
if (!window.__gearcore_draw_patched) {
  window.__gearcore_draw_patched = true
  const attempt = (what, fn) => {
    try { fn() } catch (err) { console.warn(`gearcore: drawing as Bokeh does (${what}): ${err}`) }
  }
  attempt("CSS variables", () => {
    const V = Bokeh.require("core/visuals/visual").VisualProperties.prototype
    V._get_css_value = function (name) { return "" }
  })
  attempt("base font size", () => {
    const P = Bokeh.require("models/plots/plot_canvas").PlotView.prototype
    const get = Object.getOwnPropertyDescriptor(P, "base_font_size").get
    Object.defineProperty(P, "base_font_size", {
      configurable: true,
      get() {
        if (this.__gc_bfs == null) this.__gc_bfs = get.call(this)
        return this.__gc_bfs
      },
    })
  })
  attempt("position stylesheets", () => {
    const S = Bokeh.require("core/dom").InlineStyleSheet.prototype
    const update = S._update
    S._update = function (css) {
      if (this.el.textContent !== css) update.call(this, css)
    }
    const G = Bokeh.require("models/renderers/glyph_renderer").GlyphRendererView.prototype
    const position = G.update_position
    G.update_position = function () {
      // only a renderer with a context menu uses its element (none of the page's do)
      if (this.model.context_menu != null) position.call(this)
    }
  })
}
"""
#: Run in the page once it is ready: on a narrow screen (a phone) the controls fold away
#: behind the header's menu button, and the plots get the page's width.
FOLD_ON_PHONES = """
if (window.innerWidth < 700) {
  const side = document.getElementById('sidebar'), button = document.getElementById('sidebar-toggle')
  if (side && side.classList.contains('show')) {
    side.classList.remove('show')
    if (button) button.setAttribute('aria-expanded', 'false')
  }
}
"""
#: Wait between a widget value arriving at the server and its watchers running. [ms]
SERVER_DEBOUNCE_MS = 0
#: The first solve starts when the page is ready, or this long after the session opened. [ms]
FIRST_SOLVE_MS = 1500
#: Live pages a server accepts; beyond it a new page gets a short "full" notice.
MAX_SESSIONS = int(os.environ.get("GEARCORE_MAX_SESSIONS", "40"))
FULL_MESSAGE = ("### The server is full\n\nIt already serves the most pages it can keep "
                "fast. Try again in a minute.")
_LIVE = set()  # ids of the dashboards of open sessions


def serve_styles_locally():
    """Every stylesheet from this server, also for a pane changed while its tab is hidden.

    Panel gives each component its stylesheets as links to its CDN and rewrites them to
    the server's own path with the document's ``dist_url``.  A pane whose text changes
    while its tab is hidden (a dynamic tab's models are detached from the document) is
    given the CDN links unrewritten, and the browser fetches them when the tab is shown
    again: an offline classroom gets console errors and unstyled widgets.  The session's
    document is the pane's own; with it the links are rewritten as for every other
    component.  Done once per server process (in this module, not in the page's script:
    Bokeh empties a session script's module when its session ends).
    """
    from panel.reactive import Reactive

    if getattr(Reactive._get_properties, "_gc_local", False):
        return
    get = Reactive._get_properties

    state = pn.state

    def _get_properties(self, doc):
        # only on the server's event loop, where curdoc is the session's document being
        # served; a thread (the PNG export) builds its own documents
        if doc is None and threading.current_thread() is threading.main_thread():
            doc = state.curdoc
        return get(self, doc)

    _get_properties._gc_local = True
    Reactive._get_properties = _get_properties


def page_scripts(doc):
    """The page's own scripts (`CSS_LOOKUP_OFF`, `FOLD_ON_PHONES`), run once it is ready."""
    from bokeh.models import CustomJS

    doc.js_on_event("document_ready", CustomJS(code=CSS_LOOKUP_OFF))
    doc.js_on_event("document_ready", CustomJS(code=FOLD_ON_PHONES))


def server_full():
    """True if `MAX_SESSIONS` pages are open already."""
    return len(_LIVE) >= MAX_SESSIONS
ZOOM_DEBOUNCE_MS = 50
#: A solve shows "solving" on the busy line once it has run this long. [ms]
BUSY_SHOW_MS = 150
#: During a series of answers (a drag), the overview strip, the readout and the status line
#: follow once no answer has come for this long, [ms]
REST_DEBOUNCE_MS = 250
#: or, during a long series, at least this often. [ms]
REST_MAX_WAIT_MS = 1000
#: The page's URL follows the parameters once they have not changed for URL_DEBOUNCE_MS,
#: or at least this often while they keep changing. [ms]
URL_MAX_WAIT_MS = 2000


#: Heights of the readout and legend lines above the plots: fixed, so that a new text never
#: re-lays out the page (and wrapping at a laptop's width stays inside them). [px]
READOUT_HEIGHT = 58
LEGEND_HEIGHT = 36
_READOUT_CSS = """
:host { line-height: 1.25; font-size: 13px; }
"""


def _fixed_height(px):
    """A pane's height, fixed (a new text never re-lays out the page) except on a phone's
    width, where its lines wrap more and it takes the height they need.  In a stylesheet,
    not the pane's `height`: Panel writes that on the element, where no rule overrides it."""
    return (f":host {{ height: {px}px; overflow: hidden; }}\n"
            "@media (max-width: 700px) { :host { height: auto; overflow: visible; } }\n")
#: Positions of the main area's tabs.
TAB_PLOTS, TAB_COMPARE, TAB_DIAGNOSTICS, TAB_SWEEP, TAB_MEASUREMENT = 0, 1, 2, 3, 4
TAB_NAMES = ("plots", "compare", "diagnostics", "sweep", "measurement")


def _r(v):
    return "n/a" if not np.isfinite(v) else f"{v:+.3f}"


def _win_copy(dash, kind):
    """A second button for window choice `kind` (the compare tab has its own row)."""
    src = dash.win_buttons[kind]
    b = pn.widgets.Button(name=src.name, width=src.width, margin=(22, 2),
                          css_classes=[f"gc-cmp-win-{kind}"])
    b.on_click(partial(dash._on_window_button, kind))
    return b


class Trailing:
    """Call `fn` once a series of `poke()` calls has paused for `quiet_ms` (a trailing
    debounce), and at least every `max_ms` while the series goes on.

    For what follows a drag but is not what the drag is about (readouts, the URL):
    each of their updates costs the browser a re-layout of the page, and during a drag
    that time belongs to the five plots.  Uses the document's timeout callbacks, so
    `fn` runs on the session's event loop.
    """

    def __init__(self, doc, fn, quiet_ms, max_ms):
        self.doc, self.fn = doc, fn
        self.quiet, self.max_wait = quiet_ms / 1000, max_ms / 1000
        self.first = self.last = None  # first and last poke of the waiting series [s]
        self.armed = False

    @property
    def waiting(self):
        return self.first is not None

    def poke(self):
        now = time.monotonic()
        if self.first is None:
            self.first = now
        self.last = now
        if not self.armed:
            self._arm(self.quiet)

    def _arm(self, seconds):
        self.armed = True
        self.doc.add_timeout_callback(self._check, max(1, int(round(seconds * 1000))))

    def _check(self):
        self.armed = False
        if self.first is None:
            return
        now = time.monotonic()
        due = min(self.last + self.quiet, self.first + self.max_wait)
        if now + 1e-3 < due:
            self._arm(due - now)
            return
        self.first = self.last = None
        self.fn()


def label_of(name):
    """Widget label: the model's name and its unit, e.g. 'C_s [N m s/rad]'."""
    unit = GearboxParams.unit(name) or "-"
    return f"{name} [{unit}]"


def param_widget(name, value, typed=False):
    """A widget for parameter `name` from its declaration (bounds, step, doc, unit).

    Sliders for linear ranges (throttled for the full run), number boxes for
    wide log ranges, counts with huge ranges, and for everything when `typed`.
    """
    par = GearboxParams.param[name]
    meta = par.metadata or {}
    doc = par.doc or ""
    label = label_of(name)
    common = {"sizing_mode": "stretch_width"}
    if name == "A":
        return pn.widgets.TextInput(name=f'{label} ("auto" or a number)', value=str(value),
                                    description=doc, **common)
    lo, hi = par.bounds
    inc = par.inclusive_bounds
    # Number boxes get no bounds in the browser: a browser-side bound keeps a typed value
    # in the box without sending it (no message, plots unchanged, the box snapping back
    # only on blur).  Every typed value reaches the server, which takes it or refuses it
    # with a message naming the range, and puts the value in force back into the box.
    if isinstance(par, param.Integer):
        if typed or hi - lo > 10_000:
            return pn.widgets.IntInput(name=f"{label} ({_range_text(lo, hi, inc)})", value=value,
                                       description=doc, **common)
        return TitledIntSlider(name=label, start=lo, end=hi, value=value, step=1, tooltip=doc,
                               **common)
    if name in LOG_SLIDERS and not typed:
        return LogSlider.make(name, value, label, doc)
    step = par.step or (hi - lo) / 1000
    if meta.get("log") or typed:
        return pn.widgets.FloatInput(name=f"{label} ({_range_text(lo, hi, inc)})", value=value,
                                     step=par.step or abs(value) * 0.1 or 1.0,
                                     description=doc, **common)
    start = lo if inc[0] else lo + step
    end = hi if inc[1] else hi - step
    digits = max(0, -int(np.floor(np.log10(step)))) if step < 1 else 0
    return TitledFloatSlider(name=label, start=start, end=end, step=step, value=value,
                             format=f"0.{'0' * digits}" if digits else "0", tooltip=doc, **common)


def _range_text(lo, hi, inc=(True, True)):
    """'0 to 2000', with '>' / '<' for an open end."""
    a = f"{lo:g}" if inc[0] else f"> {lo:g}"
    b = f"{hi:g}" if inc[1] else f"< {hi:g}"
    return f"{a} to {b}" if inc[0] and inc[1] else f"{a}, {b}"


#: Parameters whose slider runs on a log-like scale that still holds 0.
LOG_SLIDERS = ("C_s",)


class LogSlider:
    """A slider over u = log10(1 + v/v0) for a parameter from 0 up to decades above v0.

    0, 5, 50 and 500 (and every decade up to the declared bound) are a similar distance
    apart on the track.  A dragged value snaps to a 1-1.2-1.5-2-2.5-3-4-5-6-8 series of
    each decade, so the round values are easy to hit; the value shown is the value in
    force (`gc-w-NAME .bk-slider-value`).  The range is read from the parameter's
    declaration.
    """

    V0 = 1.0  # the scale's knee, in the parameter's unit
    NICE = (1.0, 1.2, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0)

    @classmethod
    def to_u(cls, v):
        return float(np.log10(1.0 + max(float(v), 0.0) / cls.V0))

    @classmethod
    def to_value(cls, u, lo, hi):
        v = cls.V0 * (10.0 ** float(u) - 1.0)
        if v <= 0.05 * cls.V0:
            v = 0.0
        else:
            k = np.floor(np.log10(v))
            grid = np.array(cls.NICE + (10.0,)) * 10.0 ** k
            v = float(grid[np.argmin(np.abs(grid - v))])
            v = float(f"{v:.6g}")
        return min(max(v, lo), hi)

    @classmethod
    def make(cls, name, value, label, doc):
        lo, hi = GearboxParams.param[name].bounds
        from bokeh.models import CustomJSTickFormatter

        # what the slider writes beside its title: the value of the position, as the server
        # snaps it (the server then puts the exact value in force back)
        fmt = CustomJSTickFormatter(args={"v0": cls.V0, "nice": list(cls.NICE), "lo": lo, "hi": hi},
                                    code="""
            let v = v0 * (Math.pow(10, tick) - 1)
            if (v <= 0.05 * v0) v = 0
            else {
              const k = Math.floor(Math.log10(v)), grid = nice.concat([10]).map(g => g * Math.pow(10, k))
              v = grid.reduce((a, b) => Math.abs(b - v) < Math.abs(a - v) ? b : a)
            }
            v = Math.min(Math.max(v, lo), hi)
            return Number(v.toPrecision(6)).toString()""")
        w = TitledFloatSlider(name=label, start=cls.to_u(lo), end=cls.to_u(hi), step=0.002,
                              value=cls.to_u(value), format=fmt, sizing_mode="stretch_width",
                              tooltip=f"{doc} (log-like scale: 0, 5, 50, 500 ... up to {hi:g})")
        w._gc_log = (lo, hi)
        return w

    @classmethod
    def shows(cls, widget, v):
        """True if the slider's position means the value `v`."""
        lo, hi = widget._gc_log
        return cls.to_value(widget.value, lo, hi) == v or abs(widget.value - cls.to_u(v)) < 1e-12


def _titled(base):
    """`base` with a `tooltip`: the browser's tooltip (a `title`) of the whole widget.

    Sliders have no `description` (the "?" icon) of their own; a row with a
    separate tooltip icon per slider doubles the page's elements, and every
    element makes each plot redraw slower.
    """

    class Titled(base):
        tooltip = param.String(default="", doc="Shown when the pointer rests on the widget.")

        _rename = {**base._rename, "tooltip": "html_attributes"}

        def _process_param_change(self, params):
            params = super()._process_param_change(params)
            if "html_attributes" in params:
                params["html_attributes"] = {"title": params["html_attributes"] or ""}
            return params

    Titled.__name__ = Titled.__qualname__ = f"Titled{base.__name__}"
    return Titled


TitledFloatSlider = _titled(pn.widgets.FloatSlider)
TitledIntSlider = _titled(pn.widgets.IntSlider)


def with_tip(widget, doc):
    """The widget with its doc as a tooltip."""
    if "description" in widget.param:
        if not widget.description:
            widget.description = doc
    elif "tooltip" in widget.param:
        widget.tooltip = doc
    return widget


class Dashboard(pn.viewable.Viewer):
    """One session's page: controls in `controls`, plots and readouts in `main`."""

    def __init__(self, pool=None, query=None, scripts=True, **params):
        super().__init__(**params)
        self.doc = pn.state.curdoc
        self._location = safe_location() if self.doc is not None else None
        self.state = DashboardState(submit=self._submit)
        self.runner = SessionRunner(pool or get_pool(), on_result=self._worker_result,
                                    on_error=self._worker_error, on_progress=self._worker_progress)
        self._syncing = False
        self._first_done = False
        self._drawn = None  # (scenario, x_unit, extent, window) of the last frame
        self._zoom_pending = False
        self._rest, self._rest_key, self._last_shown = None, None, 0.0
        self._busy_pending = self._busy_shown = False
        self._rest_timer = Trailing(self.doc, self._rest_later, REST_DEBOUNCE_MS,
                                    REST_MAX_WAIT_MS) if self.live else None
        self._url_timer = Trailing(self.doc, self._write_url, URL_DEBOUNCE_MS,
                                   URL_MAX_WAIT_MS) if self.live else None
        self._setting_range = False
        self._link_window = None  # the zoom window of the link opened, until first drawn
        self.plots = PanelSet()
        self._build_controls()
        self._build_main()
        self._build_tabs()
        self.state.param.watch(self._on_run, ["run", "reference"])
        self.state.param.watch(self._on_x_unit, ["x_unit"])
        self.state.param.watch(self._on_busy, ["busy", "progress"])
        self.state.param.watch(self._on_message, ["message", "message_kind"])
        self.state.param.watch(self._on_values, ["values"])
        self.state.param.watch(lambda *e: self._sync_widgets(self.state.values),
                               ["scenario", "preset", "x_unit"])
        self.state.param.watch(self._schedule_url, ["values", "scenario", "x_unit"])
        self.plots.x_range.on_change("start", self._on_range)
        self.plots.x_range.on_change("end", self._on_range)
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
            self.state.apply_query(query, request=False)
            self._apply_link_view()
            pn.state.onload(self._first_request)
            # and if the page's "ready" event is late (hidden tabs can hold it back), solve anyway
            # once its websocket is open
            self.doc.add_timeout_callback(partial(self._first_request, True), FIRST_SOLVE_MS)
        else:
            self.state.apply_query(query)
            self._apply_link_view()

    def _apply_link_view(self):
        """The view a link holds (app.state.VIEW_KEYS and the pinned reference); a value
        that cannot be used is named in a message and left at its default."""
        view, problems = self.state.view, []
        if view.get("win"):
            try:
                a, b = (float(v) for v in view["win"].split(","))
                if not (np.isfinite(a) and np.isfinite(b) and a < b):
                    raise ValueError
                self._link_window = (a, b)
            except ValueError:
                problems.append("win must be two increasing numbers 'start,end' in the time unit; "
                                "the default window is shown.")
        if view.get("clip"):
            clip = [c for c in view["clip"].split(",") if c in ("Kd1", "Ad")]
            self.clip.value = clip
        if view.get("lesson"):
            name = view["lesson"]
            if name in self.lessons.names:
                self.lessons.show(name)
                self.side_tabs.active = 1
                if self._link_window is not None:
                    self._lesson_zoom = None
            else:
                problems.append(f"lesson={name[:40]!r} is not a lesson; none is shown.")
        if view.get("done"):  # the lessons' progress
            dropped = self.lessons.set_done(view["done"])
            if dropped:
                problems.append(f"done={','.join(dropped)[:40]!r}: not lessons of this page; "
                                "left out of the progress.")
        if view.get("tab"):
            if view["tab"] in TAB_NAMES:
                self.main_tabs.active = TAB_NAMES.index(view["tab"])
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
                asyncio.ensure_future(self._pin_from_link(p, scenario))

    async def _pin_from_link(self, p, scenario):
        """Solve a link's pinned reference in a worker process and pin it."""
        try:
            r = await self._compute(gearcore.simulate, p.to_dict(), scenario, lane="pin")
        except JobCancelled:
            return  # the page closed meanwhile
        except Exception as exc:  # noqa: BLE001 - reported, the page goes on
            self._on_doc(self.state._say, "The link's pinned reference could not be solved: "
                         f"{exc}", "warning")
            return
        run = Run(0, scenario, r.signals, r.meta, r.params_dict())
        self._on_doc(setattr, self.state, "reference", run)

    @property
    def live(self):
        """True in a browser session (timers and next-tick callbacks exist); False in tests
        that build the page without a server, where everything happens at once."""
        return self.doc is not None and self.doc.session_context is not None

    # ------------------------------------------------------------------
    # worker <-> state (the runner calls back on the event loop, outside the
    # document lock: hop onto the document with a next-tick callback)
    # ------------------------------------------------------------------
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
        _LIVE.add(id(self))
        self.state.request()

    def _submit(self, req):
        log.debug("session %x: request %d (%s)", id(self), req.generation, req.scenario)
        self.runner.submit(req)

    def _on_doc(self, fn, *args):
        if self.live:
            self.doc.add_next_tick_callback(partial(fn, *args))
        else:
            fn(*args)

    def _worker_result(self, gen, scenario, out):
        self._on_doc(self._take_result, gen, scenario, out)

    def _take_result(self, gen, scenario, r):
        shown = self.state.accept(Run(gen, scenario, r.signals, r.meta, r.params_dict()))
        log.debug("session %x: answer %d (%s) %s", id(self), gen, scenario,
                  "drawn" if shown else "stale, dropped")

    def _worker_error(self, gen, text):
        log.debug("session %x: request %d failed: %s", id(self), gen, text or "(superseded)")
        kind = "warning" if text == BUSY_MESSAGE else "danger"
        self._on_doc(self.state.fail, gen, text, kind)

    def _worker_progress(self, gen, fraction):
        self._on_doc(self.state.set_progress, gen, fraction)

    def _closed(self, session_context):
        # the runner frees its slot and, a moment later, hands the memory of closed pages
        # back to the system (app.memory.release_memory)
        self.runner.close()
        _LIVE.discard(id(self))

    # ------------------------------------------------------------------
    # controls
    # ------------------------------------------------------------------
    def _build_controls(self):
        s = self.state
        v = s.values
        self.widgets = {}
        self.preset = pn.widgets.Select(name="Preset (named parameter set)",
                                        options=list(gearcore.PRESETS), value=s.preset, css_classes=["gc-preset"],
                                        description="\n".join(f"{k}: {d}" for k, d in
                                                              gearcore.presets().items()),
                                        sizing_mode="stretch_width")
        self.preset.param.watch(lambda e: self._guard(s.apply_preset, e.new), "value")
        self.reset = pn.widgets.Button(name="Reset", button_type="default", css_classes=["gc-reset"],
                                       description="Back to the chosen preset's values.")
        self.reset.on_click(lambda e: s.reset())
        self.scenario = pn.widgets.RadioButtonGroup(
            name="Scenario", options={"steady": "steady", "full run (4 periods)": "full"},
            value=s.scenario, button_type="primary", button_style="outline", css_classes=["gc-scenario"],
            description=s.param.scenario.doc, sizing_mode="stretch_width")
        self.scenario.param.watch(lambda e: self._guard(setattr, s, "scenario", e.new), "value")
        self.x_unit = pn.widgets.RadioButtonGroup(
            name="Time axis", options={"time [ms]": "ms", "mesh periods [T]": "T"}, value=s.x_unit,
            css_classes=["gc-xunit"],
            button_style="outline", sizing_mode="stretch_width")
        self.x_unit.param.watch(lambda e: self._guard(setattr, s, "x_unit", e.new), "value")

        cards = []
        for title, names in GROUPS.items():
            ws = []
            for name in names:
                w = param_widget(name, v[name])
                if name == "n_sync_rpm":
                    # short enough for the sidebar (the rest is the tooltip)
                    w.name = "motor speed n_sync_rpm [rpm]"
                    doc = ("Synchronous speed of the motor. The rated speed n_rated_rpm "
                           "follows at the same rated slip, so the operating speed moves with it.")
                else:
                    doc = GearboxParams.param[name].doc
                self._bind(w, name)
                self.widgets[name] = w
                ws.append(with_tip(w, doc))
            cards.append(pn.Card(*ws, title=title, collapsed=False, sizing_mode="stretch_width",
                                 margin=(2, 0)))
        cards.insert(4, self._fault_card(v))
        # built when first opened: keeps the page light for everyone who never opens it
        self.other_card = pn.Card(title="Other parameters (geometry, inertias, motor, periods, "
                                  "sampling)", collapsed=True, sizing_mode="stretch_width",
                                  margin=(2, 0))
        self.other_card.param.watch(self._build_other, "collapsed")
        cards.append(self.other_card)

        # in chunks, refused in the browser over the limit: a big file cannot close the page
        self.file_in = ChunkedUpload(on_file=self._on_file, on_too_large=self._file_too_large,
                                     max_bytes=MAX_PARAMS_FILE_BYTES, css_classes=["gc-load"],
                                     sizing_mode="stretch_width")
        self.dl_json = pn.widgets.FileDownload(callback=self._params_file, filename="gearcore_params.json",
                                               label="Parameters (JSON)", button_type="default", css_classes=["gc-dl-json"],
                                               sizing_mode="stretch_width")
        files = pn.Card(
            pn.pane.Markdown("**Load parameters** (a JSON file as written by *Parameters (JSON)* or "
                             "read by `gearcore simulate --params`)", margin=(0, 5)),
            self.file_in, self.dl_json,
            title="Parameter files", collapsed=False, sizing_mode="stretch_width", margin=(2, 0))
        self.controls = pn.Column(
            pn.Row(self.preset, pn.Column(pn.Spacer(height=18), self.reset, width=90),
                   sizing_mode="stretch_width"),
            pn.pane.Markdown("**Scenario**", margin=(0, 5)), self.scenario,
            pn.pane.Markdown("**Time axis**", margin=(0, 5)), self.x_unit,
            *cards, files, sizing_mode="stretch_width")

    def _build_other(self, event=None):
        if self.other_card.collapsed or len(self.other_card.objects):
            return
        v = self.state.values
        rows = []
        for name in OTHER:
            w = param_widget(name, v[name], typed=True)
            self._bind(w, name)
            self.widgets[name] = w
            rows.append(with_tip(w, GearboxParams.param[name].doc))
        self.other_card.objects = rows

    def _fault_card(self, v):
        z1 = v["z1"]
        self.f_kind = pn.widgets.Select(name="fault kind", options=FAULT_KINDS, value="none",
                                        description="A local fault of one pinion tooth (MODEL.md 8).",
                                        sizing_mode="stretch_width")

        def slider(cls, name, lo, hi, step, value):
            return cls(name=name, start=lo, end=hi, step=step, value=value,
                       sizing_mode="stretch_width")

        self.f_tooth = slider(TitledIntSlider, "tooth [-] (pinion tooth number)",
                              0, z1 - 1, 1, 3)
        self.f_factor = slider(TitledFloatSlider,
                               "stiffness factor [-] (share of C left)", 0.0, 1.0, 0.005, 0.25)
        self.f_depth = slider(TitledFloatSlider, "pit depth depth_um [um]",
                              0.0, 1000.0, 1.0, 20.0)
        self.f_start = slider(TitledFloatSlider, "pit start [-] (fraction of T)",
                              0.0, 1.0, 0.01, 0.3)
        self.f_end = slider(TitledFloatSlider, "pit end [-] (fraction of T)",
                            0.0, 1.0, 0.01, 0.6)
        self._fault_docs = {
            self.f_tooth.name: "Which pinion tooth is faulty (0 .. z1-1); the hover shows the "
                               "tooth in mesh.",
            self.f_factor.name: "Cracked tooth: its stiffness is multiplied by this factor "
                                "(the paper's Figs. 13-15 use 0.68, 0.25 and 0.075).",
            self.f_depth.name: "Pitting: depth of the pit, added to the tooth error.",
            self.f_start.name: "Pitting: where the pit starts in the tooth's mesh period.",
            self.f_end.name: "Pitting: where the pit ends in the tooth's mesh period.",
        }
        self.f_note = pn.pane.Markdown("", visible=False, margin=(0, 5))
        for w in (self.f_kind, self.f_tooth, self.f_factor, self.f_depth, self.f_start, self.f_end):
            if isinstance(w, pn.widgets.Select):
                w.param.watch(lambda e: self._fault_changed(), "value")
            else:
                w.param.watch(partial(self._live, self._fault_changed_value), "value")
                w.param.watch(partial(self._final, self._fault_changed_value), "value_throttled")
        for w, key in ((self.f_kind, "kind"), (self.f_tooth, "tooth"), (self.f_factor, "factor"),
                       (self.f_depth, "depth"), (self.f_start, "start"), (self.f_end, "end")):
            w.css_classes = [f"gc-fault-{key}"]
        self._fault_rows = [(w, with_tip(w, self._fault_docs[w.name])) for w in
                            (self.f_tooth, self.f_factor, self.f_depth, self.f_start, self.f_end)]
        self._fault_visibility()
        return pn.Card(self.f_kind, *[row for _, row in self._fault_rows], self.f_note,
                       title="Local fault", collapsed=False, sizing_mode="stretch_width",
                       margin=(2, 0))

    def _fault_visibility(self):
        k = self.f_kind.value
        show = {self.f_tooth: k != "none", self.f_factor: k == "stiffness",
                self.f_depth: k == "pitting", self.f_start: k == "pitting", self.f_end: k == "pitting"}
        for w, row in self._fault_rows:
            vis = show[w]
            for obj in (w, row):
                if obj.visible != vis:
                    obj.visible = vis

    def _faults_from_widgets(self):
        k = self.f_kind.value
        if k == "none":
            return []
        f = {"kind": k, "tooth": int(self.f_tooth.value)}
        if k == "stiffness":
            f["factor"] = float(self.f_factor.value)
        elif k == "pitting":
            f.update(depth_um=float(self.f_depth.value), start=float(self.f_start.value),
                     end=float(self.f_end.value))
        return [f]

    def _fault_changed_value(self, _value):
        self._fault_changed()

    def _fault_changed(self):
        if self._syncing:
            return
        self._fault_visibility()
        if not self.state.set_params(faults=self._faults_from_widgets()):
            self._sync_widgets(self.state.values)

    def _guard(self, fn, *args):
        if not self._syncing:
            fn(*args)

    def _bind(self, w, name):
        w.css_classes = [*w.css_classes, f"gc-w-{name}"]
        # Panel waits SERVER_DEBOUNCE_MS (50 ms by default) after a value arrives before
        # telling the watchers; the session runner already coalesces requests, so the
        # wait is only latency.
        w._debounce = SERVER_DEBOUNCE_MS
        apply = partial(self._apply, name, w)
        if isinstance(w, pn.widgets.TextInput):
            w.param.watch(lambda e: self._guard(apply, e.new), "value")
        elif "value_throttled" in w.param:
            w.param.watch(partial(self._live, apply), "value")
            w.param.watch(partial(self._final, apply), "value_throttled")
        else:
            w.param.watch(lambda e: self._guard(apply, e.new), "value")

    def _live(self, apply, event):
        """Live slider value: followed in the steady view; the full run waits for release."""
        if self._syncing or self.state.scenario != "steady":
            return
        apply(event.new)

    def _final(self, apply, event):
        if self._syncing or event.new is None:
            return
        apply(event.new)

    def _apply(self, name, widget, value):
        s = self.state
        if name == "A":
            text = str(value).strip()
            try:
                value = "auto" if text == "auto" else float(text)
            except ValueError:
                s._say(f'Parameter \'A\' must be "auto" or a number, not {text!r}.', "warning")
                self._sync_widgets(s.values)
                return
        if getattr(widget, "_gc_log", None) is not None:
            value = LogSlider.to_value(value, *widget._gc_log)
        if name == "n_sync_rpm":
            ratio = s.values["n_rated_rpm"] / s.values["n_sync_rpm"]
            ok = s.set_params(n_sync_rpm=value, n_rated_rpm=round(float(value) * ratio, 9))
        else:
            ok = s.set_params(**{name: value})
        if not ok:
            self._sync_widgets(s.values)

    def _on_values(self, event):
        self._sync_widgets(event.new)

    def _sync_widgets(self, values):
        """Show `values` in the widgets without triggering requests."""
        self._syncing = True
        try:
            for name, w in self.widgets.items():
                v = values[name]
                if name == "A":
                    v = str(v)
                if getattr(w, "_gc_log", None) is not None:
                    if not LogSlider.shows(w, v):
                        w.value = LogSlider.to_u(v)
                elif w.value != v:
                    w.value = v
            z1 = values["z1"]
            if self.f_tooth.end != z1 - 1:
                self.f_tooth.param.update(end=z1 - 1, value=min(self.f_tooth.value, z1 - 1))
            faults = values["faults"]
            if faults:
                f = faults[0]
                self.f_kind.value = f["kind"]
                self.f_tooth.value = int(f["tooth"])
                if f["kind"] == "stiffness":
                    self.f_factor.value = float(f["factor"])
                elif f["kind"] == "pitting":
                    self.f_depth.value = float(f["depth_um"])
                    self.f_start.value = float(f["start"])
                    self.f_end.value = float(f["end"])
            elif self.f_kind.value != "none":
                self.f_kind.value = "none"
            self._fault_visibility()
            more = len(faults) - 1
            self.f_note.object = (f"{len(faults)} faults are set (from a file or link); the controls "
                                  "show the first, and changing them keeps only that one."
                                  if more > 0 else "")
            self.f_note.visible = more > 0
            if self.preset.value != self.state.preset:
                self.preset.value = self.state.preset
            if self.scenario.value != self.state.scenario:
                self.scenario.value = self.state.scenario
            if self.x_unit.value != self.state.x_unit:
                self.x_unit.value = self.state.x_unit
        finally:
            self._syncing = False

    # ------------------------------------------------------------------
    # main area
    # ------------------------------------------------------------------
    def _build_main(self):
        s = self.state
        # One fixed-size pane for the busy indicator and the progress bar: changing its
        # text never changes the page layout (spinner widgets toggling classes or
        # visibility make the browser lay the whole page out again on every solve).
        self.busy = pn.pane.HTML(self._busy_html(False, None), width=150, height=40,
                                 margin=(4, 5), css_classes=["gc-busy"],
                                 stylesheets=[_BUSY_CSS])
        self.status = pn.pane.HTML("", css_classes=["gc-status"], sizing_mode="stretch_width",
                                   margin=(4, 5), stylesheets=[_fixed_height(40)])
        self.alert = pn.pane.Alert("", alert_type="warning", visible=False,
                                   sizing_mode="stretch_width", css_classes=["gc-message"],
                                   margin=(0, 5))
        self.pin = pn.widgets.Button(name="Pin as reference", button_type="primary",
                                     description="Keep the current run and overlay it in grey on "
                                                 "all five plots until cleared.", width=140,
                                     css_classes=["gc-pin"])
        self.pin.on_click(lambda e: s.pin())
        self.unpin = pn.widgets.Button(name="Clear reference", disabled=True, width=130,
                                       css_classes=["gc-unpin"])
        self.unpin.on_click(lambda e: s.clear_pin())
        self.readout = pn.pane.HTML("", css_classes=["gc-readout"], sizing_mode="stretch_width",
                                    margin=(2, 5), stylesheets=[_READOUT_CSS, _fixed_height(READOUT_HEIGHT)])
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
        # one-click windows (gearcore.plotting.WINDOWS)
        self.win_buttons = {}
        for kind, label in (("3T", "3 T"), ("rev", "1 pinion rev."), ("all", "all")):
            # (no tooltip: it would open over the button beside it)
            b = pn.widgets.Button(name=label, width=95 if kind == "rev" else 55,
                                  css_classes=[f"gc-win-{kind}"], margin=(5, 2))
            b.on_click(partial(self._on_window_button, kind))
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
            css_classes=["gc-legend"], stylesheets=[_READOUT_CSS, _fixed_height(LEGEND_HEIGHT)])
        self.main_top = pn.Column(
            pn.Row(self.busy, self.status,
                   sizing_mode="stretch_width"),
            self.alert, sizing_mode="stretch_width")
        window_row = pn.FlexBox(pn.pane.HTML("<small>window:</small>", width=50, margin=(12, 2)),
                            *self.win_buttons.values(),
                            pn.pane.HTML("<small>y: 1st&ndash;99th pct</small>", width=95,
                                         margin=(12, 2)),
                            self.clip, css_classes=["gc-window-row"])
        self.plots_tab = pn.Column(
            pn.FlexBox(self.pin, self.unpin, window_row, self.dl_range, self.dl_png, self.dl_csv,
                       self.dl_npz, sizing_mode="stretch_width", css_classes=["gc-plot-tools"]),
            self.readout, self.plot_legend, self.plot_pane, sizing_mode="stretch_width")
        self.compare = None  # built when first opened
        self._compare_slot = pn.Column(sizing_mode="stretch_width", margin=0)

    def _build_compare(self):
        """The compare tab: two chosen signals as z-scores on one plot, and the difference
        current minus pinned; they share the five panels' window."""
        names = {f"{sym} [{unit}]": n for n, sym, unit, _ in PANELS}
        view = self.state.view
        cmp = (view.get("cmp") or "Kd,Da").split(",")
        pick = [c if c in names.values() else d for c, d in zip(cmp + ["", ""], ("Kd", "Da"))][:2]
        diff = view.get("diff") if view.get("diff") in names.values() else "Da"
        self.cmp_a = pn.widgets.Select(name="signal 1 (blue)", options=names, value=pick[0],
                                       css_classes=["gc-cmp-a"], width=170)
        self.cmp_b = pn.widgets.Select(name="signal 2 (red)", options=names, value=pick[1],
                                       css_classes=["gc-cmp-b"], width=170)
        self.cmp_diff = pn.widgets.Select(name="difference of", options=names, value=diff,
                                          css_classes=["gc-cmp-diff"], width=170)
        for w in (self.cmp_a, self.cmp_b, self.cmp_diff):
            w.param.watch(lambda e: (self._update_compare(), self._schedule_url()), "value")
        self.cmp_readout = pn.pane.HTML("", css_classes=["gc-cmp-readout"], sizing_mode="stretch_width",
                                        margin=(2, 5),
                                        stylesheets=[_READOUT_CSS, _fixed_height(READOUT_HEIGHT)])
        self.compare = CompareSet(self.plots.x_range)
        note = pn.pane.HTML(
            f"<small>Normalisation: {COMPARE_NORMALISATION}. The window is the one of the five "
            "panels (zoom here or there). The difference reads the pinned run at the current "
            "run's sample times (linear interpolation); A_d of both with the current run's A."
            "</small>", sizing_mode="stretch_width", margin=(0, 5),
            stylesheets=[_READOUT_CSS, _fixed_height(READOUT_HEIGHT)])
        self._compare_slot.objects = [
            pn.FlexBox(self.cmp_a, self.cmp_b, self.cmp_diff, *[_win_copy(self, k) for k in self.win_buttons],
                       sizing_mode="stretch_width"),
            self.cmp_readout, note,
            pn.pane.Bokeh(self.compare.layout, sizing_mode="stretch_width", css_classes=["gc-compare"])]

    def _update_compare(self):
        """Redraw the compare tab from the shown run and window (only while it is open)."""
        if self.compare is None or self.main_tabs.active != TAB_COMPARE:
            return
        s, run = self.state, self.state.run
        if run is None or self._drawn is None:
            return
        ref = s.reference.as_mapping() if s.reference is not None else None
        cf = compare_frame(run.as_mapping(), s.x_unit, self._drawn["window"], self.cmp_a.value,
                           self.cmp_b.value, ref, self.cmp_diff.value)
        with held(self.doc):
            self.compare.apply(cf, s.x_unit)
            self.cmp_readout.object = self._compare_html(cf)

    def _compare_html(self, cf):
        sym = {n: sy for n, sy, *_ in PANELS}
        a, b = sym[cf["a"]], sym[cf["b"]]
        w0, w1 = self._drawn["window"]
        unit = "ms" if self.state.x_unit == "ms" else "T"
        ref = (f"pinned reference: <b>r = {_r(cf['r_ref'])}</b>" if cf["has_ref"] else
               "no pinned reference (<i>Pin as reference</i> to compare)")
        return (f"<b>Pearson r</b>({a}, {b}) over {w0:.5g}&ndash;{w1:.5g} {unit}: current run "
                f"<b class='gc-cmp-r'>r = {_r(cf['r'])}</b> · {ref} <small>({cf['samples']:,} "
                "samples) · r = +1: they rise and fall together; 0: no linear relation; "
                "&minus;1: one rises as the other falls</small>")

    def _build_tabs(self):
        """Lessons beside the controls; Diagnostics and Sweep beside the five panels."""
        self._lesson_zoom = None
        self.lessons = LessonsView(self.state, on_focus=self._outline, on_pin=self._lesson_pin,
                                   width=350, height=300)
        self.lessons.param.watch(self._lesson_loaded, "generation")
        self.lessons.param.watch(self._schedule_url, ["active", "lesson", "done"])
        # Diagnostics and Sweep are built when first opened: most pages never open them,
        # and their figures would add to every page's build
        self.diagnostics = self.sweep = None
        self._diag_slot = pn.Column(sizing_mode="stretch_width", margin=0)
        self._sweep_slot = pn.Column(sizing_mode="stretch_width", margin=0)
        self._diag_of = None  # the parameters the Diagnostics tab shows
        self.side_tabs = pn.Tabs(("Controls", self.controls), ("Lessons", self.lessons),
                                 dynamic=True, sizing_mode="stretch_width", css_classes=["gc-side-tabs"])
        self.measurement = None  # the Measurement tab, built when first opened
        self._meas_slot = pn.Column(sizing_mode="stretch_width", margin=0)
        self.main_tabs = pn.Tabs(("Force and acceleration", self.plots_tab),
                                 ("Compare (overlay)", self._compare_slot),
                                 ("Diagnostics", self._diag_slot), ("Sweep", self._sweep_slot),
                                 ("Measurement", self._meas_slot),
                                 dynamic=True, sizing_mode="stretch_width", css_classes=["gc-main-tabs"])
        self.main_tabs.param.watch(self._on_tab, "active")
        self.side_tabs.param.watch(self._schedule_url, "active")
        self.main = pn.Column(self.main_top, self.main_tabs, sizing_mode="stretch_width")

    async def _compute(self, fn, *args, lane=None):
        """Run ``fn(*args)`` in a solver worker process as this session's job: the one
        entry of the tabs' work (counted, time-limited, cancelled by a newer job of the
        same `lane` (default: the tab) or the page closing; `SessionRunner.run_job`)."""
        return await self.runner.run_job(fn, *args, lane=lane)

    def _on_tab(self, event=None):
        tab = self.main_tabs.active
        p = self.state.params
        if event is not None:
            self._schedule_url()
        if tab == TAB_COMPARE:
            if self.compare is None:
                self._build_compare()
            self._update_compare()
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
        for name, fig in self.plots.figures.items():
            on = name == signal
            color, width = (FOCUS_COLOR, 3) if on else ("#e5e5e5", 1)
            if fig.outline_line_color != color or fig.outline_line_width != width:
                fig.outline_line_color, fig.outline_line_width = color, width
        if signal is not None and self.main_tabs.active != TAB_PLOTS:
            self.main_tabs.active = TAB_PLOTS

    def _lesson_pin(self, p, scenario):
        """A lesson's second run (the paper's grey curve): solved and pinned; None unpins."""
        if p is None:
            self.state.reference = None
        elif self.live:
            asyncio.ensure_future(self._pin_from_link(p, scenario))

    def _lesson_loaded(self, event):
        w = self.lessons.window
        self._lesson_zoom = (self.lessons.generation, w) if w is not None else None
        if w is not None and self.state.x_unit != w[2]:
            self.state.x_unit = w[2]

    def __panel__(self):
        return pn.Row(pn.Column(self.side_tabs, width=380), self.main, sizing_mode="stretch_width")

    # -- watchers ---------------------------------------------------------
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

    def _on_x_unit(self, event):
        run = self.state.run
        if run is None or self._drawn is None:
            return
        old = self._drawn
        w0, w1 = old["window"]
        f = x_scale(run.meta, event.new) / x_scale(run.meta, event.old)
        self._draw(window=(w0 * f, w1 * f), keep=True)

    def _on_run(self, *events):
        self.unpin.disabled = self.state.reference is None
        for w in (self.dl_csv, self.dl_npz, self.dl_png):
            w.disabled = self.state.run is None
        keep = all(e.name == "reference" for e in events)
        z, run = self._lesson_zoom, self.state.run
        if z is not None and run is not None and run.generation >= z[0]:
            # the run a lesson asked for: show the step's window
            self._lesson_zoom = None
            self._draw(window=z[1][:2])
        else:
            self._draw(keep=keep)
        if any(e.name == "reference" for e in events):
            self._schedule_url()
        if self.main_tabs.active == TAB_DIAGNOSTICS and not keep:
            self._on_tab()

    def _first_window(self, run):
        """The window of a run shown first (or of a new scenario): the link's, else 3 T of
        settled running in the steady view and the whole record of a full run."""
        link, self._link_window = self._link_window, None
        if link is not None:
            return link
        kind = "3T" if run.scenario == "steady" else "all"
        return default_window(run.as_mapping(), self.state.x_unit, kind)

    def _on_window_button(self, kind, event=None):
        run = self.state.run
        if run is None:
            return
        self._draw(window=default_window(run.as_mapping(), self.state.x_unit, kind))

    def _on_clip(self, event):
        self._draw(keep=True)
        self._schedule_url()

    def _draw(self, window=None, keep=False):
        """Draw the shown run (and reference) in one batch."""
        s = self.state
        run = s.run
        if run is None:
            return
        old = self._drawn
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
        fr = frame(run.as_mapping(), s.x_unit, window, ref, y_hint=hint, whole_record=True, clip=clip,
                   y_window=False)
        if window is not None and (fr["window"][0] < fr["extent"][0] - 1e-9
                                   or fr["window"][1] > fr["extent"][1] + 1e-9):
            fr = frame(run.as_mapping(), s.x_unit, None, ref, whole_record=True, clip=clip)
        self._show(fr, set_window=True, status=self._status_html())
        self._drawn = {"scenario": run.scenario, "x_unit": s.x_unit, "extent": fr["extent"],
                       "window": fr["window"]}
        if old is None or old["window"] != fr["window"]:
            self._schedule_url()
        self._update_compare()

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
        text = self.state.status()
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
            ref = f" <span class='gc-r-ref'>(pinned: {_r(st['r_ref_' + key])})</span>" if has_ref else ""
            return f"<span class='{cls}'>r({name}) = {_r(st['r_' + key])}</span>{ref}"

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
        if run is None or self._drawn is None:
            return
        xr = self.plots.x_range
        if xr.start is None or xr.end is None or xr.end <= xr.start:
            return
        ref = self.state.reference.as_mapping() if self.state.reference is not None else None
        fr = frame(run.as_mapping(), self.state.x_unit, (xr.start, xr.end), ref, whole_record=True,
                   clip=tuple(self.clip.value))
        fr["window"] = (float(xr.start), float(xr.end))
        self._show(fr, set_window=False, overview=False)
        self._drawn["window"] = fr["window"]
        self._schedule_url()
        self._update_compare()

    # -- URL ------------------------------------------------------------------
    def _schedule_url(self, *events):
        if self._url_timer is not None:
            self._url_timer.poke()

    def _view_now(self):
        """What the address holds of the view (app.state.VIEW_KEYS), from the widgets."""
        v = {"win": None, "tab": None, "lesson": None, "clip": None}
        if self._drawn is not None:
            w0, w1 = self._drawn["window"]
            v["win"] = f"{w0:.6g},{w1:.6g}"
        if self.main_tabs.active != TAB_PLOTS:
            v["tab"] = TAB_NAMES[self.main_tabs.active]
        if self.lessons.active:
            v["lesson"] = self.lessons.lesson
        v["done"] = ",".join(self.lessons.done) or None
        if self.clip.value:
            v["clip"] = ",".join(self.clip.value)
        if self.compare is not None:
            v["cmp"] = f"{self.cmp_a.value},{self.cmp_b.value}"
            v["diff"] = self.cmp_diff.value
        return v

    def _write_url(self):
        loc = self._location
        if loc is None:
            return
        self.state.set_view(**self._view_now())
        q = self.state.query()
        search = f"?{q}" if q else ""
        if loc.search != search:
            loc.search = search

    # -- files ------------------------------------------------------------------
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
        signals, meta = run.signals, run.meta
        if window is not None:
            scale = x_scale(run.meta, self.state.x_unit)
            t = np.asarray(signals["t"])
            keep = (t * scale >= window[0]) & (t * scale <= window[1])
            signals = {k: np.asarray(v)[keep] for k, v in signals.items()}
            meta = {**meta, "window_s": [window[0] / scale, window[1] / scale]}
        return gearcore.Result(signals, meta, GearboxParams.from_dict(run.params))

    def _dl_window(self):
        """The window the files hold: None for the whole record."""
        if self.dl_range.value == "window" and self._drawn is not None:
            return tuple(self._drawn["window"])
        return None

    def _dl_name(self, ext):
        part = "_window" if self._dl_window() is not None else ""
        return f"gearcore_{self.state.run.scenario}{part}.{ext}"

    async def _csv_file(self):
        # written in a thread: a full run's CSV takes a second or two, other sessions go on
        self.dl_csv.filename = self._dl_name("csv")
        return await asyncio.to_thread(self._write, "to_csv", self._dl_window())

    async def _npz_file(self):
        self.dl_npz.filename = self._dl_name("npz")
        return await asyncio.to_thread(self._write, "to_npz", self._dl_window())

    def _write(self, method, window=None):
        buf = io.BytesIO()
        getattr(self._result(window), method)(buf)
        buf.seek(0)
        return buf

    async def _png_file(self):
        run = self.state.run
        ref = self.state.reference
        window = self._drawn["window"] if self._drawn else None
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
            self._on_doc(self.state._say, f"The PNG could not be made: {exc}", "warning")
            raise
        finally:
            try:
                os.unlink(path)
            except OSError:
                pass
        self._on_doc(self.state._clear_message_if, "info")
        return io.BytesIO(data)
