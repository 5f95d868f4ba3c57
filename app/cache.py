"""The server-wide result cache: answers of successful solves and jobs, bounded in bytes.

Identical requests are common (a class at the defaults and the presets), so the
answers are kept, least recently used first out, keyed by the canonical JSON of the
request, and a hit is answered at once, without the pool.

- A solve's answer is its `gearcore.Result`, kept as it is: its signal arrays are
  made read-only and shared by every session served from the cache; each hit is a
  new Result around them, its ``meta`` a copy marked ``meta["cached"] = True``.
- A job's answer (a diagnosis, a sweep table) is kept pickled: each hit is a copy
  of its own, whatever the job returns.  A job whose arguments are not plain JSON
  data (an uploaded file's bytes) is not cached.

Bounded by the bytes of the signals (the pickles' for jobs): ``$GEARCORE_CACHE_MB``,
default 256; 0 turns it off.  Used from the server's event loop; a lock makes it
safe from other threads too.
"""

from __future__ import annotations

import json
import pickle
import threading
from collections import OrderedDict

from gearcore import Result

from .jobs import Failure
from .settings import cache_mb_from_env

__all__ = ["ResultCache"]


class ResultCache:
    """Answers of successful solves and jobs, least recently used first out, bounded in bytes.

    Parameters
    ----------
    max_mb : float, optional
        Bound on the answers kept. [MB] Default: ``$GEARCORE_CACHE_MB``, else
        `app.settings.CACHE_MB`; 0 turns the cache off.
    """

    def __init__(self, max_mb=None):
        mb = cache_mb_from_env() if max_mb is None else float(max_mb)
        self.max_bytes = int(mb * 1e6)
        self.nbytes = 0
        self.hits = 0
        self.misses = 0
        self._entries = OrderedDict()  # key -> (answer, nbytes), oldest first
        self._lock = threading.Lock()

    @property
    def enabled(self):
        return self.max_bytes > 0

    def __len__(self):
        return len(self._entries)

    @staticmethod
    def key(params, scenario):
        """The cache key of a solve, or None if its parameters are not plain JSON data."""
        try:
            return json.dumps([params, scenario], sort_keys=True, separators=(",", ":"),
                              allow_nan=False)
        except (TypeError, ValueError):
            return None

    @classmethod
    def job_key(cls, fn, args):
        """The cache key of the job ``fn(*args)``, or None if `args` are not plain JSON data."""
        name = f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', repr(fn))}"
        return cls.key(list(args), f"job:{name}")

    @staticmethod
    def size(answer):
        """Bytes of a Result's signal arrays (of a pickled job answer: its length). [B]"""
        if isinstance(answer, bytes):
            return len(answer)
        return sum(int(getattr(v, "nbytes", 0)) for v in answer.signals.values())

    def get(self, key):
        """A copy of the answer stored under `key` (a Result: marked ``meta["cached"]``), or None."""
        if key is None or not self.enabled:
            return None
        with self._lock:
            hit = self._entries.get(key)
            if hit is None:
                self.misses += 1
                return None
            self._entries.move_to_end(key)
            self.hits += 1
        answer = hit[0]
        if isinstance(answer, bytes):
            return pickle.loads(answer)
        # a new Result around the shared (read-only) arrays: a session may change its own
        return Result(answer.signals, {**answer.meta, "cached": True}, answer.params_dict())

    def put(self, key, answer):
        """Keep a Result (its arrays become read-only) or a job's answer, not a `Failure`;
        True if kept."""
        if key is None or not self.enabled:
            return False
        if isinstance(answer, Failure):
            return False
        if isinstance(answer, Result):
            signals = answer.signals
            entry = Result(signals, dict(answer.meta), answer.params_dict())
        else:
            try:
                entry = pickle.dumps(answer, protocol=pickle.HIGHEST_PROTOCOL)
            except Exception:  # noqa: BLE001 - an answer that does not pickle is not kept
                return False
        n = self.size(entry)
        if n > self.max_bytes:
            return False
        if isinstance(entry, Result):
            for v in signals.values():
                if hasattr(v, "flags"):
                    v.flags.writeable = False  # shared by every session served from the cache
        with self._lock:
            old = self._entries.pop(key, None)
            if old is not None:
                self.nbytes -= old[1]
            self._entries[key] = (entry, n)
            self.nbytes += n
            while self.nbytes > self.max_bytes:
                _, (_, m) = self._entries.popitem(last=False)
                self.nbytes -= m
        return True

    def clear(self):
        with self._lock:
            self._entries.clear()
            self.nbytes = 0
