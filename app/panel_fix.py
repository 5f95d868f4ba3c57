"""A repair of Panel's websocket write queue: no change to a page is left unsent.

Panel (panel.io.document) writes a session's model changes straight to its websocket.
When the socket is busy (a plot's data still being written), the changes are queued
as messages (`_WRITE_MSGS`) behind a flag (`_WRITE_BLOCK`), and a task
(`_dispatch_msgs`) writes them once the socket is free.  That task returns at once
when the flag is not set, and a running task clears the flag when it has written
what it took.  So a message queued while a task was writing, whose own task starts
after the first one cleared the flag, stays in the queue until some later change
pushes it out, and on a page that then goes quiet that is never:

- the address kept a C_s from the middle of a drag while the slider and the plots
  showed the value the drag ended on (the browser had every message but the last);
- the same can hold back any last change: a readout, a plot's last data.

`install()` wraps the task so that a queued message restores the flag before the
task looks at it; the task then writes the queue as it always does.  The wrap is
applied once, at the import of `app.page` (every served page), and only where
Panel's write queue has the shape described (Panel 1.5 to 1.9 at least): otherwise
it does nothing and `installed()` says so (tests/test_panel_fix.py fails then, so a
Panel upgrade is looked at).
"""

from __future__ import annotations

import panel.io.document as _document

__all__ = ["install", "installed"]

_NAMES = ("_dispatch_msgs", "_WRITE_BLOCK", "_WRITE_MSGS", "_dispatch_write_task")


def _wrap(dispatch):
    async def dispatch_msgs(doc):
        if doc in _document._WRITE_MSGS and doc not in _document._WRITE_BLOCK:
            # queued after the previous task released the queue: write it now
            _document._WRITE_BLOCK[doc] = True
        return await dispatch(doc)

    dispatch_msgs._gearcore_fix = True
    dispatch_msgs.__wrapped__ = dispatch
    return dispatch_msgs


def installed():
    """True if Panel's write task is the repaired one."""
    return getattr(getattr(_document, "_dispatch_msgs", None), "_gearcore_fix", False)


def install():
    """Repair Panel's write task (once; a no-op where its write queue differs)."""
    if installed() or not all(hasattr(_document, n) for n in _NAMES):
        return installed()
    # the module looks `_dispatch_msgs` up by name each time it schedules the task
    _document._dispatch_msgs = _wrap(_document._dispatch_msgs)
    return True
