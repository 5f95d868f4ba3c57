"""The server's ``GEARCORE_*`` settings, read from the environment and checked.

`settings` reads them all and raises `SettingError` (one line naming the variable
and its allowed values) for the first bad one; `app.app_hooks` calls it before the
server takes its first page and stops the server on an error.  The module's
constants are the values at import (a bad value leaves the default here: `settings`
reports it).  No panel, no gearcore: the pool, the cache and the runner read these.
"""

from __future__ import annotations

import math
import os

__all__ = ["SettingError", "settings", "cache_mb_from_env", "START_METHOD", "WORKERS",
           "MAX_QUEUED_PER_WORKER", "BUSY_WAIT_SECONDS", "CACHE_MB"]


class SettingError(ValueError):
    """A ``GEARCORE_*`` environment variable holds a value the server cannot use."""


def _shown(text):
    return text if len(text) <= 30 else text[:27] + "..."


def _env_number(name, default, kind, lo, hi=None, what=""):
    """``$name`` as `kind` (int or float) within [lo, hi]; `default` if unset or empty.

    Raises `SettingError` with one line naming the variable and its allowed values.
    """
    text = os.environ.get(name, "").strip()
    if not text:
        return default
    allowed = (f"an integer from {lo} to {hi}" if kind is int and hi is not None else
               f"an integer >= {lo}" if kind is int else
               f"a number from {lo:g} to {hi:g}" if hi is not None else f"a number >= {lo:g}")
    try:
        value = kind(text) if len(text) <= 30 else None
    except ValueError:
        value = None
    if value is None or value != value or not lo <= value <= (math.inf if hi is None else hi):
        raise SettingError(f"{name}={_shown(text)!r} is not allowed; allowed: {allowed}{what}.")
    return value


def _env_choice(name, default, choices):
    text = os.environ.get(name, "").strip()
    if not text:
        return default
    if text not in choices:
        raise SettingError(f"{name}={_shown(text)!r} is not allowed; allowed: {', '.join(choices)}.")
    return text


def settings():
    """The server's ``GEARCORE_*`` settings: a dict (variable name -> value).

    Raises `SettingError` (one line naming the variable and its allowed values) for
    the first bad one.
    """
    return {
        "GEARCORE_START_METHOD": _env_choice("GEARCORE_START_METHOD", "spawn",
                                             ("spawn", "forkserver")),
        "GEARCORE_WORKERS": _env_number("GEARCORE_WORKERS", 2, int, 1, 64,
                                        " (solver processes)"),
        "GEARCORE_MAX_QUEUED": _env_number("GEARCORE_MAX_QUEUED", 4, int, 1, 1000,
                                           " (solves and jobs per worker)"),
        "GEARCORE_CACHE_MB": _env_number("GEARCORE_CACHE_MB", 256.0, float, 0.0, 1e6,
                                         " megabytes (0 turns the result cache off)"),
        "GEARCORE_BUSY_WAIT": _env_number("GEARCORE_BUSY_WAIT", 20.0, float, 0.0, 3600.0,
                                          " seconds"),
        "GEARCORE_MAX_SESSIONS": _env_number("GEARCORE_MAX_SESSIONS", 40, int, 1, 100_000,
                                             " (open pages)"),
        "GEARCORE_LOG_SOLVES": _env_choice("GEARCORE_LOG_SOLVES", "0", ("0", "1")),
    }


def _setting(name, default):
    """One setting at import; a bad value leaves the default here (`settings` reports it)."""
    try:
        return settings()[name]
    except SettingError:
        return default


#: Start method of the worker processes (never fork: the server has threads).
START_METHOD = _setting("GEARCORE_START_METHOD", "spawn")
#: Number of worker processes.
WORKERS = _setting("GEARCORE_WORKERS", 2)
#: Solves waiting or running per worker (all sessions) beyond which a new one is refused.
MAX_QUEUED_PER_WORKER = _setting("GEARCORE_MAX_QUEUED", 4)
#: How long a solve waits for room in a full queue before the session is told "busy". [s]
BUSY_WAIT_SECONDS = _setting("GEARCORE_BUSY_WAIT", 20.0)
#: Default size of the server-wide result cache (``$GEARCORE_CACHE_MB`` at pool creation). [MB]
CACHE_MB = 256.0


def cache_mb_from_env():
    """``$GEARCORE_CACHE_MB`` as a number of megabytes (`CACHE_MB` if unset). [MB]"""
    text = os.environ.get("GEARCORE_CACHE_MB", "").strip()
    if not text:
        return CACHE_MB
    try:
        mb = float(text)
    except ValueError:
        mb = float("nan")
    if not mb >= 0 or mb == float("inf"):
        raise ValueError(f"GEARCORE_CACHE_MB must be a number of megabytes >= 0 (0 turns the "
                         f"result cache off), not {text!r}.")
    return mb
