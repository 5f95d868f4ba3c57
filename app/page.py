"""The page of one session: the template around the dashboard, built when it is wanted.

A page asked for by a plain HTTP GET (a browser's first request, but also curl, a
chat's link preview or a crawler) gets the template with two empty slots and the
page's scripts: a few dozen models.  The dashboard itself
(`app.views.Dashboard`: some 450 models, most of a second of server CPU) is built into
the slots when the browser reports the page ready over its websocket (Bokeh's
"document_ready" event, which Panel turns into `pn.state.onload`).  A GET that never
connects, or a client that connects but runs no JavaScript, costs the server the empty
template only, holds no solver slot and starts no solve.

Why not also build after a delay when the report is late: until the report comes,
Panel counts the session as not yet connected and drops model changes on the
assumption that the whole document will be sent later; but the browser holds the
template already, so a dashboard built then never reaches it (a blank page).

A session opened over the websocket directly (`bokeh.client.pull_session`, which
runs no JavaScript and so never reports ready) is built at once, as before.

The server-full check (`app.views.server_full`) is made when the dashboard would be
built, so pages that never connect do not count.
"""

from __future__ import annotations

import logging

import panel as pn
from bokeh.settings import settings as bokeh_settings
from panel.io.document import hold
from panel.io.resources import LOCAL_DIST
from panel.io.state import set_curdoc

from . import panel_fix
from .text import safe_location
from .views import FULL_MESSAGE, Dashboard, page_scripts, server_full

__all__ = ["build_page", "TITLE"]

#: Each dashboard built, at DEBUG: shown with GEARCORE_LOG_SOLVES=1 (app_hooks.py)
log = logging.getLogger("gearcore.app")
TITLE = "gearcore: inter-teeth force and acceleration, live"

# no change to a page left in Panel's write queue (the address of a drag's last value)
panel_fix.install()


def _template(sidebar, main):
    # Bootstrap: every resource is served by the server itself (no web fonts from elsewhere)
    return pn.template.BootstrapTemplate(
        title=TITLE,
        sidebar=[sidebar],
        main=[main],
        sidebar_width=390,
        header_background="#1f4e9c",
        # The template's default busy spinner is one object shared by every page, kept in
        # step with Panel's global busy state: each event of any page then redraws it on
        # all pages, a cost that grows with the square of the pages open.  The page has
        # its own busy line (Dashboard.busy).
        busy_indicator=None,
        # a phone lays the page out at its own width (the sidebar folds away)
        meta_viewport="width=device-width, initial-scale=1",
        # and the title wraps there instead of running off the screen
        raw_css=["@media (max-width: 700px) { #header .title { font-size: 1.05rem; "
                 "white-space: normal; } }"],
    )


def _full_notice():
    return pn.pane.Markdown(FULL_MESSAGE, css_classes=["gc-full"])


def _over_websocket(doc):
    """True for a session the websocket opened itself (no HTTP GET of the page before it)."""
    ctx = doc.session_context if doc is not None else None
    request = getattr(ctx, "request", None) if ctx is not None else None
    path = str(getattr(request, "path", "") or "") if request is not None else ""
    return path.endswith("/ws")


def _styles_from_here(doc):
    """Give a session opened by its websocket the stylesheet links a served page has.

    Bokeh drops the session of a page whose browser has not connected within the unused
    session lifetime (30 s; a busy machine's browser, a class opening the page at once)
    and opens a new one when the websocket comes.  Panel sets the links of the
    components' stylesheets, its `dist_url`, only when it serves the page's HTML, so the
    new session's components linked Panel's CDN: an offline classroom got console
    errors and unstyled widgets.  With server resources (the default, and the image's
    BOKEH_RESOURCES=server) the links point at this server, as for a served page.
    """
    if doc is None or "dist_url" in doc._template_variables:
        return
    if str(bokeh_settings.resources(default="server")).startswith("server"):
        rel = pn.state.rel_path
        doc._template_variables["dist_url"] = f"{rel}/{LOCAL_DIST}" if rel else LOCAL_DIST


def build_page(doc):
    """Serve the page of session `doc` (called by app/main.py)."""
    # the page's location first: Panel's own reading of the link fails on some texts
    # (app.text.safe_location), and the template reads it when it is served
    safe_location()
    if _over_websocket(doc):
        _styles_from_here(doc)
        if server_full():
            _full_notice().servable(title="gearcore")
            return
        dashboard = Dashboard()
        log.debug("session %x: dashboard built (websocket session)", id(dashboard))
        # the document's model index is rebuilt once, not after each of the template's roots
        with doc.models.freeze():
            _template(dashboard.side_tabs, dashboard.main).servable()
        return
    side = pn.Column(sizing_mode="stretch_width", margin=0, css_classes=["gc-side-slot"])
    main = pn.Column(pn.pane.HTML("<p style='color: #555'>Opening the dashboard&hellip;</p>",
                                  css_classes=["gc-opening"]),
                     sizing_mode="stretch_width", margin=0, css_classes=["gc-main-slot"])
    page_scripts(doc)
    with doc.models.freeze():
        _template(side, main).servable()

    def build():
        with set_curdoc(doc):
            if server_full():
                main.objects = [_full_notice()]
                return
            dashboard = Dashboard(scripts=False)
            log.debug("session %x: dashboard built (the page is ready)", id(dashboard))
            # both slots in one message to the browser
            with hold(doc):
                side.objects = [dashboard.side_tabs]
                main.objects = [dashboard.main]

    pn.state.onload(build)
