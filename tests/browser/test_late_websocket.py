"""A browser that connects late still gets every resource from the server.

Bokeh drops a page's session when its browser has not opened the websocket within the
unused-session lifetime (30 s by default: a busy machine, a class opening the page at
once) and opens a new session when the websocket comes.  That session's stylesheets
used to link Panel's CDN (an offline classroom: console errors, unstyled widgets).
Here the lifetime is 1.5 s and the page's scripts are held back for 5 s, so the page's
first session is gone before it connects; the test checks that it really is (the
server's log names the session opened by its websocket).
"""

import time
from urllib.parse import urlparse

import pytest

from conftest import CHROMIUM, CHROMIUM_ARGS, JS_HELPERS, start_server, stop_server

pytestmark = pytest.mark.browser

LOOPBACK = {"127.0.0.1", "localhost", "::1", "[::1]"}


@pytest.fixture(scope="module")
def quick_server(tmp_path_factory):
    srv, fh = start_server(tmp_path_factory.mktemp("late"),
                           args_extra=["--unused-session-lifetime", "1500",
                                       "--check-unused-sessions", "500"])
    yield srv
    stop_server(srv, fh)


def test_a_page_connecting_after_its_session_was_dropped_is_served_locally(browser, quick_server):
    ctx = browser.new_context(viewport={"width": 1500, "height": 1000})
    try:
        outside, held, errors = [], [], []

        def route(r):
            url = r.request.url
            host = urlparse(url).hostname or ""
            if not (url.startswith(("data:", "blob:")) or host in LOOPBACK):
                outside.append(url)
                r.abort()
            elif "/static/js/bokeh" in url and not released:
                held.append(r)  # the page's scripts wait
            else:
                r.continue_()

        released = False
        ctx.route("**/*", route)
        page = ctx.new_page()
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.add_init_script(JS_HELPERS)
        page.goto(quick_server.url, wait_until="commit")
        for _ in range(100):
            if held:
                break
            page.wait_for_timeout(100)
        assert held, "the page asked for no BokehJS script"
        time.sleep(5.0)  # three lifetimes: the first session is dropped
        released = True
        for r in held:
            r.continue_()
        page.wait_for_function("() => window.gc && gc.ready()", timeout=180_000, polling=200)
        page.wait_for_load_state("networkidle")
        log = quick_server.log.read_text(errors="replace")
        assert "dashboard built (websocket session)" in log, "the page kept its first session"
        urls = page.evaluate(
            "(() => { const out = []; for (const m of gc.doc()._all_models.values()) {"
            " if (m.type === 'ImportedStyleSheet') out.push(m.url) }"
            " return out })()")
        assert urls
        assert [u for u in urls if u.startswith("http") and urlparse(u).hostname not in LOOPBACK] == []
        assert outside == [], outside
        assert errors == [], errors
    finally:
        ctx.close()
