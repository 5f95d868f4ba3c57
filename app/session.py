"""The session glue of a page: the address, the debounces, the count of open pages.

- `Address`: the page's address follows the parameters and the view (the state's
  `query`) once they pause (`Trailing`), so a copied link holds what is on screen.
- `Trailing`: a trailing debounce on the session's event loop, for what follows a drag
  but is not what the drag is about (the URL, the readouts).
- the count of open pages (`server_full`, `FULL_MESSAGE`), the page's own scripts
  (`page_scripts`) and every stylesheet served by this server (`serve_styles_locally`).
"""

from __future__ import annotations

import os
import threading
import time
from functools import partial

import panel as pn

__all__ = ["Address", "Trailing", "serve_styles_locally", "page_scripts", "server_full",
           "FULL_MESSAGE", "MAX_SESSIONS", "FIRST_SOLVE_MS", "opened", "closed", "on_document"]

#: The page's URL follows the parameters once they have not changed for URL_DEBOUNCE_MS,
#: or at least this often while they keep changing. [ms]
URL_DEBOUNCE_MS = 400
URL_MAX_WAIT_MS = 2000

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

#: The first solve starts when the page is ready, or this long after the session opened. [ms]
FIRST_SOLVE_MS = 1500
#: Live pages a server accepts; beyond it a new page gets a short "full" notice.
MAX_SESSIONS = int(os.environ.get("GEARCORE_MAX_SESSIONS", "40"))
FULL_MESSAGE = ("### The server is full\n\nIt already serves the most pages it can keep "
                "fast. Try again in a minute.")
_LIVE = set()  # ids of the dashboards of open sessions



def on_document(doc):
    """``call_soon(fn, *args)``: ``fn(*args)`` on the session's document at its next tick
    (the runner answers from the event loop, outside the document's lock), or at once
    without a served session (tests)."""
    def call_soon(fn, *args):
        if doc is not None and doc.session_context is not None:
            doc.add_next_tick_callback(partial(fn, *args))
        else:
            fn(*args)
    return call_soon


def opened(page):
    """Count `page` as open (`server_full`)."""
    _LIVE.add(id(page))


def closed(page):
    _LIVE.discard(id(page))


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



class Address:
    """The page's address (Panel's `Location`): the state's `query` with the view the page
    shows (`view_now()`: the zoom window, the tab, the lesson step, ...), written once the
    changes pause (URL_DEBOUNCE_MS, at least every URL_MAX_WAIT_MS).

    Without a live session (`doc` None or not served) nothing is written."""

    def __init__(self, state, location, doc, live, view_now):
        self.state, self.location, self.view_now = state, location, view_now
        self.timer = Trailing(doc, self.write, URL_DEBOUNCE_MS, URL_MAX_WAIT_MS) if live else None

    def schedule(self, *events):
        if self.timer is not None:
            self.timer.poke()

    def write(self):
        loc = self.location
        if loc is None:
            return
        self.state.set_view(**self.view_now())
        q = self.state.query()
        search = f"?{q}" if q else ""
        if loc.search != search:
            loc.search = search
