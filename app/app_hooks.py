"""Server hooks of the `app` directory: start and warm the solver processes at server start.

Importing this file (bokeh does, when the server starts) loads the page's code: panel,
bokeh and the views, so the first page does not pay for it.
"""

import logging
import os
import sys

import numpy as np
from bokeh.settings import settings as bokeh_settings

import app.views  # noqa: F401  (panel, bokeh, scipy.signal of the Diagnostics tab, ...)
from app.pool import get_pool, shutdown_pool
from app.settings import SettingError, settings
from gearcore.plotting.frames import frame


def on_server_loaded(server_context):
    """Create the worker pool now, so no user waits for the compiled kernel to load."""
    try:
        settings()
    except SettingError as exc:
        # a server that cannot run its solves must not answer /liveness and serve blank
        # pages: one line naming the variable and its allowed values, and stop
        sys.stderr.write(f"gearcore: {exc}\n")
        sys.stderr.flush()
        os._exit(2)

    if os.environ.get("GEARCORE_LOG_SOLVES", "") not in ("", "0"):
        # each request of each session and its fate, in the server's log
        log = logging.getLogger("gearcore.app")
        log.setLevel(logging.DEBUG)
        handler = logging.StreamHandler()
        handler.setFormatter(logging.Formatter("%(asctime)s %(name)s %(message)s"))
        log.addHandler(handler)
    # Bokeh checks every new page's document for developer mistakes (a plot without
    # renderers and the like; it only logs them): a tenth of a page's build, spent on
    # every page, for a page that does not change.  tests/test_server_limits.py runs
    # the same checks on one page.
    bokeh_settings.perform_document_validation.set_value(False)
    get_pool()
    _warm_page_code()


def _warm_page_code():
    """Import what a page needs and load the compiled plotting helpers now (about 3 s).

    Otherwise the first page to open pays for it, and every page opening beside it
    waits too: the server builds pages one after the other.
    """
    t = np.linspace(0.0, 0.01, 64)
    signals = {name: np.sin(2e3 * t) for name in ("Kd", "Da", "Dv", "Kd1", "Ad", "tau")}
    signals.update(t=t, tooth=np.zeros(t.size, dtype=np.int16), period=np.full(t.size, 4, dtype=np.int8))
    frame({"signals": signals, "meta": {"T": 1e-3, "T_n": 1e-4}}, "ms")


def on_server_unloaded(server_context):
    shutdown_pool()
