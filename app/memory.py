"""Memory of closed pages handed back to the system, a moment after they close.

`release_memory` runs `gc.collect()` and glibc's ``malloc_trim(0)`` (best effort,
at most once every `RELEASE_INTERVAL` seconds); `release_memory_soon` schedules one
on the server's event loop, shared by every session that closes meanwhile
(`SessionRunner.close` asks for it).
"""

from __future__ import annotations

import asyncio
import ctypes
import gc
import sys
import threading
import time

__all__ = ["release_memory", "release_memory_soon", "RELEASE_INTERVAL", "RELEASE_DELAY"]

#: Shortest interval between two memory releases after sessions close. [s]
RELEASE_INTERVAL = 5.0
#: Delay between a session's close and the release (the server drops the page's
#: document after the close hooks have run). [s]
RELEASE_DELAY = 1.0

_RELEASE_LOCK = threading.Lock()
_last_release = -1e9  # time.monotonic() of the last release
_release_due = None  # when the scheduled release should run (None: none scheduled)
_malloc_trim = None  # glibc's malloc_trim, looked up once (False: not available)


def release_memory(force=False):
    """Hand freed memory back to the system: `gc.collect()`, then glibc's ``malloc_trim(0)``.

    Best effort and rate-limited: does nothing (returns False) if the last
    release was less than `RELEASE_INTERVAL` ago, unless `force`.
    """
    global _last_release, _malloc_trim
    with _RELEASE_LOCK:
        now = time.monotonic()
        if not force and now - _last_release < RELEASE_INTERVAL:
            return False
        _last_release = now
    gc.collect()
    if _malloc_trim is None:
        _malloc_trim = False
        if sys.platform.startswith("linux"):
            try:
                _malloc_trim = ctypes.CDLL("libc.so.6").malloc_trim  # glibc only (not musl)
                _malloc_trim.argtypes, _malloc_trim.restype = [ctypes.c_size_t], ctypes.c_int
            except (OSError, AttributeError):
                _malloc_trim = False
    if _malloc_trim:
        try:
            _malloc_trim(0)
        except Exception:  # noqa: BLE001 - best effort
            pass
    return True


def release_memory_soon(loop=None):
    """Schedule one `release_memory` on `loop` a moment from now (one at a time).

    Several sessions closing together share one release, run at least
    `RELEASE_DELAY` after the last of them asked and `RELEASE_INTERVAL` after
    the previous one.  Without a running loop it releases now (rate-limited).
    """
    global _release_due

    def run():
        global _release_due
        with _RELEASE_LOCK:
            _release_due = None
        release_memory(force=True)

    if loop is None or loop.is_closed():
        try:
            loop = asyncio.get_running_loop()
        except RuntimeError:
            release_memory()
            return
    with _RELEASE_LOCK:
        now = time.monotonic()
        # one is scheduled (unless it is long overdue: its loop stopped before it ran)
        if _release_due is not None and now <= _release_due + RELEASE_INTERVAL:
            return
        delay = max(RELEASE_DELAY, _last_release + RELEASE_INTERVAL - now)
        _release_due = now + delay
    try:
        loop.call_soon_threadsafe(loop.call_later, delay, run)
    except RuntimeError:  # the loop is closed
        with _RELEASE_LOCK:
            _release_due = None
        release_memory()
