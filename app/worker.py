"""Solver processes for the dashboard: one pool per server, one runner per session.

`SolverPool` is a `concurrent.futures.ProcessPoolExecutor` with an explicit
start method (spawn by default, ``$GEARCORE_START_METHOD`` to change it) whose
workers load the compiled kernel in their initializer, so the first user does
not wait for compilation.  Two shared arrays, one slot per session, carry a
cancellation mark and the progress of the running solve between the server and
the workers without a manager process:

- ``cancel[slot] = g`` asks the worker to stop every solve of that session
  numbered g or lower; `solve`'s progress callback checks it between chunks
  of the integration and returns False, which cancels the solve;
- ``progress[slot]`` is the fraction done, written by the same callback and
  read by the server ten times a second while a full run is in flight.

A third array, ``worker_pid[slot]``, holds the pid of the worker that took the
slot's solve (0 while it only waits in the queue), and ``started[slot]`` the
wall time it did (the time limit counts from there).

A worker that dies (killed, out of memory, a crash in compiled code) breaks the
executor: every solve in it fails with `BrokenProcessPool`, and the executor
terminates its other workers.  Whoever notices first builds and warms a new one
(`SolverPool.rebuild`), noting which workers ended on their own (an exit code
other than the executor's SIGTERM).  Then each session decides for itself:

- its solve ran on a worker that ended on its own: it is told in plain words
  (`CRASH_MESSAGE`);
- its solve ran on a worker the executor terminated, or only waited in the
  queue: it is resubmitted on the new pool, without a word to the user (once
  for a solve that had started; always for one that had not).

A solve that does not answer within its time limit plus a grace period gets its
own worker killed the same way, and its session the timeout message.

Identical requests are common (a class at the defaults and the presets), so a
server-wide `ResultCache` keeps the answers of successful solves, keyed by the
parameters and the scenario and bounded by the bytes of their signals
(``$GEARCORE_CACHE_MB``, default 256; 0 turns it off).  A hit is answered at
once, without the pool, with ``meta["cached"] = True``.  The cached signal
arrays are shared by every session that gets them, so they are made read-only.

When a session closes, `SessionRunner.close` drops its callbacks and, a moment
later (at most once every few seconds, server-wide), runs `gc.collect()` and
glibc's ``malloc_trim(0)`` so the memory of closed pages goes back to the system.

`SessionRunner` coalesces a session's requests: at most one solve in flight and
one pending, always the newest (a newer request replaces the pending one).  A
superseded full run is cancelled; a superseded steady run is short (its own
time limit bounds it) and its answer is still offered to the state, which
draws it only if it is newer than what is shown (see `app.state`).
"""

from __future__ import annotations

import asyncio
import copy
import ctypes
import gc
import json
import math
import multiprocessing
import os
import signal
import sys
import threading
import time
import weakref
from collections import OrderedDict
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

__all__ = ["SolverPool", "SessionRunner", "ResultCache", "get_pool", "solve", "run_job",
           "release_memory", "settings", "SettingError", "estimate_steps", "cost_message",
           "JobCancelled", "MAX_SECONDS", "GRACE_SECONDS", "JOB_SECONDS", "STEP_BUDGET",
           "HEAVY_STEPS", "START_METHOD", "WORKERS", "CACHE_MB"]

class SettingError(ValueError):
    """A ``GEARCORE_*`` environment variable holds a value the server cannot use."""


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
        shown = text if len(text) <= 30 else text[:27] + "..."
        raise SettingError(f"{name}={shown!r} is not allowed; allowed: {allowed}{what}.")
    return value


def _env_choice(name, default, choices):
    text = os.environ.get(name, "").strip()
    if not text:
        return default
    if text not in choices:
        shown = text if len(text) <= 30 else text[:27] + "..."
        raise SettingError(f"{name}={shown!r} is not allowed; allowed: {', '.join(choices)}.")
    return text


def settings():
    """The server's ``GEARCORE_*`` settings, read from the environment and checked.

    Returns a dict (variable name -> value); raises `SettingError` (one line naming
    the variable and its allowed values) for the first bad one.  `app.app_hooks`
    calls it before the server takes its first page, and stops the server on an error.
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
#: Wall-time limit given to simulate(max_seconds=...) per scenario. [s]
MAX_SECONDS = {"steady": 10.0, "full": 60.0}
#: Extra time before a silent worker is killed. [s]
GRACE_SECONDS = 15.0
#: Solves waiting or running per worker (all sessions) beyond which a new one is refused.
MAX_QUEUED_PER_WORKER = _setting("GEARCORE_MAX_QUEUED", 4)
#: Sessions that can have a slot in the shared arrays at once (more still work, without
#: progress or cancellation).
N_SLOTS = 1024
#: Default size of the server-wide result cache (``$GEARCORE_CACHE_MB`` at pool creation). [MB]
CACHE_MB = 256.0
#: Times one request is sent to the pool at most (the first try and the resubmissions
#: after another session's solve broke the pool).
MAX_ATTEMPTS = 4
#: Shortest interval between two memory releases after sessions close. [s]
RELEASE_INTERVAL = 5.0
#: Delay between a session's close and the release (the server drops the page's
#: document after the close hooks have run). [s]
RELEASE_DELAY = 1.0

# --------------------------------------------------------------------------
# In the worker process
# --------------------------------------------------------------------------
_CANCEL = None
_PROGRESS = None
_STARTED = None
_WORKER_PID = None
_JOB_CANCEL = None
_JOB_STARTED = None
_JOB_PID = None


def _init_worker(cancel, progress, started, worker_pid, barrier, jobs=None):
    """Worker initializer: keep the shared arrays, load the compiled kernel, wait for the others.

    The barrier holds every worker until all have loaded the kernel, so the
    warm-up tasks land one per worker and `SolverPool.wait_ready` means ready.
    """
    global _CANCEL, _PROGRESS, _STARTED, _WORKER_PID, _JOB_CANCEL, _JOB_STARTED, _JOB_PID
    _CANCEL, _PROGRESS, _STARTED, _WORKER_PID = cancel, progress, started, worker_pid
    if jobs is not None:
        _JOB_CANCEL, _JOB_STARTED, _JOB_PID = jobs
    import gearcore

    gearcore.simulate(scenario="steady", settle_mesh=0, show_mesh=2)
    try:
        barrier.wait(timeout=120)
    except Exception:  # noqa: BLE001 - a worker that never came: go on without it
        pass


def _warm():
    """A no-op task; submitting one per worker starts them all at once."""
    return os.getpid()


def solve(slot, generation, params, scenario, max_seconds):
    """Run one simulation in a worker and return plain, picklable data.

    Returns
    -------
    dict
        ``{"status": "ok", "signals", "meta", "params", "pid"}``, or
        ``{"status": "cancelled"}``, or ``{"status": "error", "kind": "input" |
        "solver" | "internal", "message": ...}``.
    """
    import gearcore

    if slot >= 0 and _STARTED is not None:
        _WORKER_PID[slot] = os.getpid()  # who runs it, should the pool break meanwhile
        _STARTED[slot] = time.time()  # the time limit counts from here, not from submission

    def progress(fraction):
        if slot < 0 or _CANCEL is None:
            return True
        _PROGRESS[slot] = fraction
        return _CANCEL[slot] < generation

    try:
        r = gearcore.simulate(params, scenario, max_seconds=max_seconds, progress=progress)
    except gearcore.SimulationCancelled:
        return {"status": "cancelled"}
    except gearcore.SimulationError as exc:
        return {"status": "error", "kind": "solver", "reason": exc.reason, "t": exc.t,
                "message": str(exc)}
    except ValueError as exc:
        return {"status": "error", "kind": "input", "message": str(exc)}
    except MemoryError:
        return {"status": "error", "kind": "internal", "message": "the run needs more memory "
                "than the server has"}
    except Exception as exc:  # noqa: BLE001 - reported to the user, the worker stays up
        return {"status": "error", "kind": "internal", "message": f"{type(exc).__name__}: {exc}"}
    return {"status": "ok", "signals": r.signals, "meta": r.meta, "params": r.params.to_dict(),
            "pid": os.getpid()}


class _JobStop(BaseException):
    """Raised in a worker's job by its alarm: cancelled or past its time limit.

    A BaseException, so that code catching Exception (a sweep records a failed
    point and goes on) lets it through.
    """


#: Interval of the alarm that checks a job's cancellation mark and time limit. [s]
JOB_CHECK_SECONDS = 0.1


def run_job(slot, generation, fn, args, max_seconds):
    """Run ``fn(*args)`` (a tab's job: a diagnosis, a sweep) in a worker; plain data back.

    Every `JOB_CHECK_SECONDS` an alarm (SIGALRM, in the worker's main thread,
    which runs the job) looks at the session's job mark (``job_cancel[slot] >=
    generation``: a newer job of the same tab, or the page closed) and at the
    time limit, and stops the job.  The compiled kernel returns to Python every
    few milliseconds, so the alarm is served within about that.

    Returns ``{"status": "ok", "value"}``, ``{"status": "cancelled"}`` or
    ``{"status": "error", "kind": "input" | "solver" | "time" | "internal", "message"}``.
    """
    import gearcore

    if slot >= 0 and _JOB_STARTED is not None:
        _JOB_PID[slot] = os.getpid()
        _JOB_STARTED[slot] = time.time()
    deadline = time.monotonic() + max_seconds
    why = []

    def stopped():
        if slot >= 0 and _JOB_CANCEL is not None and _JOB_CANCEL[slot] >= generation:
            return "cancelled"
        if time.monotonic() > deadline:
            return "time"
        return None

    def alarm(signum, frame):
        reason = stopped()
        if reason is not None and not why:
            why.append(reason)
            raise _JobStop(reason)

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, JOB_CHECK_SECONDS, JOB_CHECK_SECONDS)
    try:
        value = fn(*args)
        reason = stopped()
        if reason is not None:  # stopped, but the job caught it as one failed point
            why.append(reason)
            raise _JobStop(reason)
    except _JobStop:
        value = None
    except gearcore.SimulationError as exc:
        return {"status": "error", "kind": "solver", "message": str(exc)}
    except ValueError as exc:
        return {"status": "error", "kind": "input", "message": str(exc)}
    except MemoryError:
        return {"status": "error", "kind": "internal",
                "message": "the job needs more memory than the server has"}
    except Exception as exc:  # noqa: BLE001 - reported to the user, the worker stays up
        return {"status": "error", "kind": "internal", "message": f"{type(exc).__name__}: {exc}"}
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)
    if why:
        if why[0] == "time":
            return {"status": "error", "kind": "time",
                    "message": f"it ran past its limit of {max_seconds:g} s and was stopped"}
        return {"status": "cancelled"}
    return {"status": "ok", "value": value}


# --------------------------------------------------------------------------
# In the server process: the cost of a run, estimated before it starts
# --------------------------------------------------------------------------
#: Solver steps a dashboard run may need at most, per scenario (about 400 times the
#: default gearbox's: 8,200 steady and 72,000 full steps).  Beyond it the run is
#: refused before it starts, with the estimate and what to change.
STEP_BUDGET = {"steady": 5_000_000, "full": 20_000_000}
#: A tab's job (dozens of steady runs, or one long one) may start only if one steady run of
#: its parameters needs at most this many steps.
JOB_STEP_BUDGET = 500_000
#: A solve estimated above this many steps is "heavy" (seconds of a worker's time; the
#: defaults need 6,800 steady and 71,000 full steps, every preset under 160,000): heavy
#: solves of all pages together take at most all workers but one, so the other pages'
#: solves always find a worker (`SolverPool.heavy_full`).
HEAVY_STEPS = 3_000_000
#: Above this fastest natural frequency the integrator's step is set by accuracy on the
#: fast mode rather than by the step limit, and the steps grow with its square
#: (measured: 2.0x, 3.7x, 6.3x the step-limit count at 173, 315 and 546 kHz). [Hz]
F_ACCURACY_HZ = 86_000.0


def estimate_steps(values, scenario):
    """Solver steps a run of `values` (a parameter dict) and `scenario` needs, about.

    From what fixes the step of the explicit integrator: at most an eighth of the
    shorter of the mesh period and the fastest natural period (`simulate.max_step`),
    over the simulated time; above `F_ACCURACY_HZ` the fast mode's accuracy makes
    it smaller still, in proportion.  Cheap (a 4x4 eigenproblem, cached).

    Returns (steps, details) with details the fastest natural frequency ``f_max_hz``,
    the step ``h`` [s] and the simulated time ``duration`` [s]; raises ValueError for
    parameters that do not validate.
    """
    from types import SimpleNamespace

    from gearcore import GearboxParams
    from gearcore.scenarios import sample_times
    from gearcore.simulate import derived, max_step

    p = SimpleNamespace(**GearboxParams.validated(dict(values)))
    d = derived(p)
    h = max_step(d)
    t = sample_times(scenario, d["T"], p)
    duration = float(t[-1]) if t.size else 0.0
    f_max = d["f_max_hz"]
    steps = duration / h * max(1.0, f_max / F_ACCURACY_HZ)
    return steps, {"f_max_hz": f_max, "f_n": d["f_n"], "h": h, "duration": duration}


def cost_message(values, scenario, budget=None, what=None):
    """'' if a run is within its step budget, else the message that refuses it."""
    budget = STEP_BUDGET.get(scenario, STEP_BUDGET["full"]) if budget is None else budget
    try:
        steps, d = estimate_steps(values, scenario)
    except (ValueError, TypeError, KeyError):
        return ""  # the solve itself gives the parameter's message
    if steps <= budget:
        return ""
    what = what or f"This {scenario} run"
    return (f"{what} would need about {steps:.2g} solver steps (allowed: at most {budget:,}): "
            f"the fastest natural frequency is {d['f_max_hz']:.3g} Hz (mesh mode f_n = "
            f"{d['f_n']:.3g} Hz), so each step is at most {d['h']:.2g} s over {d['duration']:.3g} s "
            "simulated. Raise the inertias (I_s, I_1p, I_2p, I_m) or lower the stiffnesses "
            "(C, k1, k2); your settings are kept.")


# --------------------------------------------------------------------------
# In the server process
# --------------------------------------------------------------------------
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


class ResultCache:
    """Answers of successful solves, least recently used first out, bounded in bytes.

    The key is the canonical JSON of the parameters (keys sorted) and the
    scenario; the size of an entry is the bytes of its signal arrays.  Used from
    the server's event loop; a lock makes it safe from other threads too.

    Parameters
    ----------
    max_mb : float, optional
        Bound on the signals kept. [MB] Default: ``$GEARCORE_CACHE_MB``, else
        `CACHE_MB`; 0 turns the cache off.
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
        """The cache key of a request, or None if its parameters are not plain JSON data."""
        try:
            return json.dumps([params, scenario], sort_keys=True, separators=(",", ":"),
                              allow_nan=False)
        except (TypeError, ValueError):
            return None

    @staticmethod
    def size(answer):
        """Bytes of the signal arrays of a worker's answer. [B]"""
        return sum(int(getattr(v, "nbytes", 0)) for v in answer.get("signals", {}).values())

    def get(self, key):
        """A copy of the answer stored under `key`, marked ``meta["cached"]``, or None."""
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
        # new containers around the shared (read-only) arrays: a session may change its own
        return {**answer, "signals": dict(answer["signals"]),
                "meta": {**answer["meta"], "cached": True},
                "params": copy.deepcopy(answer["params"])}

    def put(self, key, answer):
        """Keep a status "ok" answer (its arrays become read-only); returns True if kept."""
        if key is None or not self.enabled or answer.get("status") != "ok":
            return False
        n = self.size(answer)
        if n > self.max_bytes:
            return False
        for v in answer["signals"].values():
            if hasattr(v, "flags"):
                v.flags.writeable = False  # shared by every session served from the cache
        entry = {**answer, "signals": dict(answer["signals"]), "meta": dict(answer["meta"]),
                 "params": copy.deepcopy(answer["params"])}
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


class SolverPool:
    """The server's worker processes (shared by every session) and its result cache.

    Parameters
    ----------
    workers : int
    start_method : {"spawn", "forkserver"}
    cache_mb : float, optional
        Size of the result cache [MB]; default ``$GEARCORE_CACHE_MB`` or `CACHE_MB`.
    """

    def __init__(self, workers=WORKERS, start_method=START_METHOD, cache_mb=None):
        if start_method == "fork":
            raise ValueError("start_method 'fork' is not safe in a threaded server; "
                             "allowed: spawn, forkserver.")
        self.workers = workers
        self.start_method = start_method
        self.ctx = multiprocessing.get_context(start_method)
        self.cancel = self.ctx.RawArray("q", N_SLOTS)
        self.progress = self.ctx.RawArray("d", N_SLOTS)
        self.started = self.ctx.RawArray("d", N_SLOTS)  # wall time a worker took the solve
        self.worker_pid = self.ctx.RawArray("q", N_SLOTS)  # pid of that worker (0: queued)
        # the same three for the session's tab jobs (their own generations)
        self.job_cancel = self.ctx.RawArray("q", N_SLOTS)
        self.job_started = self.ctx.RawArray("d", N_SLOTS)
        self.job_pid = self.ctx.RawArray("q", N_SLOTS)
        self._jobs = 0  # tab jobs submitted and not answered, all sessions
        self.cache = ResultCache(cache_mb)
        self._lock = threading.Lock()
        self._queued = 0  # solves submitted and not answered, all sessions
        self._executor = None
        self._warm_futures = []
        self._free = list(range(N_SLOTS - 1, -1, -1))
        self._ended = weakref.WeakKeyDictionary()  # broken executor -> pids ended on their own
        self.restarts = 0
        self.closed = False  # shut down (start() opens it again)
        self.submits = 0  # solves sent to the workers (cache hits are not)

    # -- life cycle --------------------------------------------------------
    def start(self):
        """Create and warm the workers (returns at once; warm-up runs in them)."""
        with self._lock:
            self.closed = False
            if self._executor is None:
                self._build()
        return self

    def _build(self):
        barrier = self.ctx.Barrier(self.workers)
        ex = ProcessPoolExecutor(max_workers=self.workers, mp_context=self.ctx,
                                 initializer=_init_worker,
                                 initargs=(self.cancel, self.progress, self.started,
                                           self.worker_pid, barrier,
                                           (self.job_cancel, self.job_started, self.job_pid)))
        self._warm_futures = [ex.submit(_warm) for _ in range(self.workers)]
        self._executor = ex

    def wait_ready(self, timeout=120.0):
        """Block until every worker has loaded the kernel; returns their pids."""
        self.start()
        return [f.result(timeout=timeout) for f in list(self._warm_futures)]

    def executor(self):
        self.start()
        return self._executor

    def rebuild(self, broken):
        """Replace executor `broken` (once, whoever notices first) by a new, warmed one.

        First notes which of its workers ended on their own (see `ended_on_its_own`).
        """
        with self._lock:
            if self._executor is not broken:
                return False
        # outside the lock: the executor's thread takes it in the futures' done callbacks
        ended = self._ended_pids(broken)
        with self._lock:
            if self._executor is not broken:
                return False
            self._ended[broken] = ended
            self._kill(broken)
            try:
                broken.shutdown(wait=False, cancel_futures=True)
            except Exception:  # noqa: BLE001 - a broken executor may complain; it is dropped
                pass
            self._build()
            self.restarts += 1
            return True

    @staticmethod
    def _ended_pids(ex):
        """Pids of the workers of broken executor `ex` that ended by themselves.

        When a worker dies, the executor fails every future and then terminates
        (SIGTERM) its other workers; wait for that (briefly), then every worker
        that ended with another exit code (SIGKILL, a crash, an exit) is one
        that broke the pool.  A worker still alive did not.
        """
        thread = getattr(ex, "_executor_manager_thread", None)
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=2.0)
        ended = set()
        for proc in list((getattr(ex, "_processes", None) or {}).values()):
            code = proc.exitcode
            if code is not None and code != -signal.SIGTERM:
                ended.add(proc.pid)
        return frozenset(ended)

    def ended_on_its_own(self, ex, pid):
        """True if worker `pid` of broken executor `ex` died by itself (not terminated by it).

        Known once `rebuild(ex)` has run; before that (or for an executor never
        rebuilt) it is found now.
        """
        with self._lock:
            ended = self._ended.get(ex)
        if ended is None:
            ended = self._ended_pids(ex)
        return pid in ended

    def kill_worker(self, ex, pid):
        """Kill the worker `pid` of executor `ex`; False if it is not one of them."""
        for proc in list((getattr(ex, "_processes", None) or {}).values()):
            if proc.pid == pid:
                try:
                    proc.kill()
                except Exception:  # noqa: BLE001 - already gone
                    pass
                return True
        return False

    @staticmethod
    def _kill(ex):
        for proc in list((getattr(ex, "_processes", None) or {}).values()):
            try:
                proc.kill()
            except Exception:  # noqa: BLE001 - already gone
                pass

    def kill_workers(self, ex=None):
        """Kill the processes of executor `ex` (default: the current one)."""
        self._kill(ex or self._executor)

    def pids(self):
        """Process ids of the current workers."""
        ex = self._executor
        return [] if ex is None else [p.pid for p in (getattr(ex, "_processes", None) or {}).values()]

    def shutdown(self, kill=True):
        """Stop the pool: no new work; every solve and job in flight is cancelled and, with
        `kill`, its worker killed at once (a server stopping does not wait for a
        minute-long run; the interpreter's exit would otherwise wait for it)."""
        with self._lock:
            self.closed = True
            ex, self._executor = self._executor, None
        for arr in (self.cancel, self.job_cancel):
            for i in range(N_SLOTS):
                arr[i] = 2**62
        if ex is not None:
            if kill:
                self._kill(ex)
            try:
                ex.shutdown(wait=False, cancel_futures=True)
            except Exception:  # noqa: BLE001 - a broken executor may complain
                pass

    # -- slots and jobs ------------------------------------------------------
    def acquire_slot(self):
        with self._lock:
            slot = self._free.pop() if self._free else -1
        if slot >= 0:
            self.cancel[slot] = 0
            self.progress[slot] = 0.0
            self.job_cancel[slot] = 0
        return slot

    def release_slot(self, slot):
        if slot >= 0:
            self.cancel[slot] = 2**62
            self.job_cancel[slot] = 2**62
            with self._lock:
                self._free.append(slot)

    def open_session(self):
        """A page opened (counted, so that the last one closing can empty the cache)."""
        with self._lock:
            self._sessions = getattr(self, "_sessions", 0) + 1

    def close_session(self):
        """A page closed; the last one empties the result cache (it serves no one then)."""
        with self._lock:
            self._sessions = max(getattr(self, "_sessions", 0) - 1, 0)
            last = self._sessions == 0
        if last and self.cache is not None:
            self.cache.clear()

    def busy(self):
        """True if more solves and jobs wait than `MAX_QUEUED_PER_WORKER` per worker."""
        return self._queued >= MAX_QUEUED_PER_WORKER * self.workers

    def heavy_full(self):
        """True if heavy solves (`HEAVY_STEPS`) hold their share of the workers: all but one."""
        return getattr(self, "_heavy", 0) >= max(1, self.workers - 1)

    def heavy_started(self, delta):
        with self._lock:
            self._heavy = getattr(self, "_heavy", 0) + delta

    def jobs_full(self):
        """True if tab jobs hold their share of the workers: all but one (at least one job
        may run), so that one worker is always left for the sessions' interactive solves."""
        return self._jobs >= max(1, self.workers - 1)

    def submit_job(self, slot, generation, fn, args, max_seconds):
        """Start one tab job (`run_job`); returns (executor, concurrent future)."""
        if slot >= 0:
            self.job_started[slot] = 0.0
            self.job_pid[slot] = 0
        with self._lock:
            if self.closed:
                raise RuntimeError("the server is stopping")
            self._jobs += 1
        ex = self.executor()
        try:
            fut = self._count(ex.submit(run_job, slot, generation, fn, args, max_seconds))
        except (BrokenProcessPool, RuntimeError):
            self.rebuild(ex)
            ex = self.executor()
            try:
                fut = self._count(ex.submit(run_job, slot, generation, fn, args, max_seconds))
            except BaseException:
                with self._lock:
                    self._jobs -= 1
                raise

        def done(_):
            with self._lock:
                self._jobs -= 1

        fut.add_done_callback(done)
        return ex, fut

    def _count(self, fut):
        with self._lock:
            self._queued += 1

        def done(_):
            with self._lock:
                self._queued -= 1

        fut.add_done_callback(done)
        return fut

    def submit(self, slot, generation, params, scenario, max_seconds):
        """Start one solve; returns (executor, concurrent future)."""
        if slot >= 0:
            self.started[slot] = 0.0
            self.worker_pid[slot] = 0
        self.submits += 1
        ex = self.executor()
        try:
            return ex, self._count(ex.submit(solve, slot, generation, params, scenario, max_seconds))
        except (BrokenProcessPool, RuntimeError):
            self.rebuild(ex)
            ex = self.executor()
            return ex, self._count(ex.submit(solve, slot, generation, params, scenario, max_seconds))


_POOL = None
_POOL_LOCK = threading.Lock()


def get_pool():
    """The server's pool (created and started on first use)."""
    global _POOL
    with _POOL_LOCK:
        if _POOL is None:
            _POOL = SolverPool().start()
        return _POOL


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


def _release_memory_soon(loop=None):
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


#: How long a solve waits for room in a full queue before the session is told "busy". [s]
BUSY_WAIT_SECONDS = _setting("GEARCORE_BUSY_WAIT", 20.0)
BUSY_POLL_SECONDS = 0.1
BUSY_MESSAGE = ("The server is busy with other solves; try again in a moment. "
                "Your settings are kept.")
CRASH_MESSAGE = ("The solver process stopped unexpectedly and was replaced by a new one. "
                 "Your settings and the last plots are kept; change any value to solve again.")


def _noop(*args):
    return None


#: Time limit of a tab's job (a diagnosis, a named sweep of a few dozen runs). [s]
JOB_SECONDS = 60.0


class JobCancelled(Exception):
    """A tab's job was superseded by a newer one of the same tab, or its page closed."""


class SessionRunner:
    """One session's requests: at most one in flight and one pending, the newest.

    A request whose answer is in the pool's result cache is answered from it
    (still through `on_result`, from the event loop) without a solve.

    Parameters
    ----------
    pool : SolverPool
    on_result : callable(generation, scenario, answer_dict)
    on_error : callable(generation, message)
    on_progress : callable(generation, fraction)
    loop : asyncio event loop, optional
        The server's loop (the running one by default).
    max_seconds : dict, optional
        Time limit per scenario [s]; default `MAX_SECONDS`.
    grace : float
        Extra time before a silent worker is killed. [s]
    cache : ResultCache, optional
        Default: the pool's (``pool.cache``; none if the pool has none).
    """

    def __init__(self, pool, on_result, on_error, on_progress=None, loop=None,
                 max_seconds=None, grace=GRACE_SECONDS, cache=None, busy_wait=None):
        self.pool = pool
        self.busy_wait = BUSY_WAIT_SECONDS if busy_wait is None else float(busy_wait)
        self.slot = pool.acquire_slot()
        getattr(pool, "open_session", _noop)()
        self.on_result = on_result
        self.on_error = on_error
        self.on_progress = on_progress or _noop
        self._loop = loop
        self.max_seconds = dict(MAX_SECONDS if max_seconds is None else max_seconds)
        self.grace = grace
        self.cache = getattr(pool, "cache", None) if cache is None else cache
        self._inflight = None
        self._pending = None
        self._closed = False
        self.started = []  # generations started, in order (for tests and the benchmark)
        self.resubmitted = []  # generations sent again after another session broke the pool
        self.job_seconds = JOB_SECONDS
        self._job_gen = 0  # number of the newest tab job of this session
        self._job_lanes = {}  # lane (the tab) -> generation of its newest job
        self._job_running = 0  # this session's jobs in the pool
        self.refused = []  # generations refused before any solve (their cost, see cost_message)

    @property
    def loop(self):
        if self._loop is None:
            self._loop = asyncio.get_event_loop()
        return self._loop

    @property
    def inflight(self):
        return self._inflight

    @property
    def pending(self):
        return self._pending

    def submit(self, req):
        """Take a request (`app.state.Request`); call from the event loop's thread."""
        if self._closed:
            return
        if self._inflight is None:
            self._launch(req)
            return
        self._pending = req
        if self._inflight.scenario == "full" or req.scenario != self._inflight.scenario:
            self._cancel(self._inflight.generation)

    def _cancel(self, generation):
        if self.slot >= 0:
            self.pool.cancel[self.slot] = max(self.pool.cancel[self.slot], generation)

    def _launch(self, req):
        self._inflight = req
        self.started.append(req.generation)
        self.loop.create_task(self._run(req))

    async def _run(self, req):
        try:
            await self._solve(req)
        except Exception as exc:  # noqa: BLE001 - never leave the session stuck
            self.on_error(req.generation, f"The solve failed: {type(exc).__name__}: {exc}")
        finally:
            self._inflight = None
            nxt, self._pending = self._pending, None
            if self._closed and self._job_running == 0:
                self._free_slot()  # kept until the solve in flight had ended
            elif nxt is not None:
                self._launch(nxt)

    async def _solve(self, req):
        gen, limit = req.generation, self.max_seconds.get(req.scenario, 60.0)
        cache = self.cache
        key = cache.key(req.params, req.scenario) if cache is not None and cache.enabled else None
        if key is not None:
            hit = cache.get(key)
            if hit is not None:
                self.on_result(gen, req.scenario, hit)
                return
        refusal = cost_message(req.params, req.scenario)
        if refusal:
            self.refused.append(gen)
            self.on_error(gen, refusal)
            return
        try:
            heavy = estimate_steps(req.params, req.scenario)[0] > HEAVY_STEPS
        except (ValueError, TypeError, KeyError):
            heavy = False  # the solve itself gives the parameter's message
        busy = getattr(self.pool, "busy", lambda: False)
        if heavy and hasattr(self.pool, "heavy_full"):
            # a fair share: heavy solves (of all pages) leave one worker to everyone else's
            end = time.monotonic() + self.busy_wait
            while self.pool.heavy_full() and time.monotonic() < end:
                if self._pending is not None or self._closed:
                    self.on_error(gen, "")  # superseded while waiting: nothing to say
                    return
                await asyncio.sleep(BUSY_POLL_SECONDS)
            if self.pool.heavy_full():
                self.on_error(gen, BUSY_MESSAGE)
                return
            self.pool.heavy_started(+1)
            try:
                await self._send(req, gen, limit, key, busy)
            finally:
                self.pool.heavy_started(-1)
            return
        await self._send(req, gen, limit, key, busy)

    async def _send(self, req, gen, limit, key, busy):
        cache = self.cache
        if busy():
            # a full queue usually drains within a second or two (a class opening the page
            # at once): wait for room, give way to a newer request, refuse only after a while
            end = time.monotonic() + self.busy_wait
            while busy() and time.monotonic() < end:
                if self._pending is not None or self._closed:
                    self.on_error(gen, "")  # superseded while waiting: nothing to say
                    return
                await asyncio.sleep(BUSY_POLL_SECONDS)
            if busy():
                self.on_error(gen, BUSY_MESSAGE)
                return
        may_retry = True  # one resubmission of a solve that had started on a surviving worker
        for attempt in range(MAX_ATTEMPTS):
            ex, out, timed_out, pid = await self._attempt(req, limit)
            if out is not None:
                break
            # the pool broke (BrokenProcessPool): a new one is built (in a thread: it waits
            # for the broken executor to finish), then: whose fault was it?
            await asyncio.to_thread(self.pool.rebuild, ex)
            if timed_out:
                self.on_error(gen, f"The solver did not answer within {limit + self.grace:g} s and "
                                   "was restarted. Your settings and the last plots are kept.")
                return
            if self._closed or self._pending is not None:
                self.on_error(gen, "")  # nobody waits for this answer any more: quiet
                return
            if getattr(self.pool, "closed", False):
                self.on_error(gen, CRASH_MESSAGE)  # the server is stopping: no new pool
                return
            if pid == 0:
                pass  # it was only queued: always send it again
            elif may_retry and not (pid is not None and self.pool.ended_on_its_own(ex, pid)):
                may_retry = False  # it ran on a worker the executor took down with the dead one
            else:
                self.on_error(gen, CRASH_MESSAGE)  # its own worker died
                return
            self.resubmitted.append(gen)
        else:
            self.on_error(gen, CRASH_MESSAGE)
            return
        status = out.get("status")
        if status == "ok":
            if key is not None:
                cache.put(key, out)
            self.on_result(gen, req.scenario, out)
        elif status == "cancelled":
            self.on_error(gen, "")
        else:
            kind = out.get("kind")
            if kind == "input":
                text = f"These parameters cannot be solved: {out['message']}"
            elif kind == "solver":
                text = (f"The solver stopped ({out.get('reason')}) at t = {out.get('t', 0):.4g} s: "
                        f"{out['message']}. Try other values; the last good plots are kept.")
            else:
                text = f"The solve failed: {out['message']}. The last good plots are kept."
            self.on_error(gen, text)

    async def _attempt(self, req, limit):
        """Send `req` to the pool once and wait for it.

        Returns (executor, answer, timed_out, pid): `answer` is the worker's dict,
        or None if the pool broke; then `timed_out` says whether this session's
        worker was killed for its time limit, and `pid` is the worker that had
        taken the solve (0: none had, it was still queued; None: unknown).
        """
        gen = req.generation
        if self.slot >= 0:
            self.pool.progress[self.slot] = 0.0
        ex, cfut = self.pool.submit(self.slot, gen, req.params, req.scenario, limit)
        fut = asyncio.wrap_future(cfut, loop=self.loop)
        started = getattr(self.pool, "started", None)  # reset to 0 by pool.submit
        worker_pid = getattr(self.pool, "worker_pid", None)
        timed_out = False
        poll = 0.1 if req.scenario == "full" else 0.5
        while True:
            done, _ = await asyncio.wait({fut}, timeout=poll)
            if done:
                break
            if req.scenario == "full" and self.slot >= 0:
                self.on_progress(gen, self.pool.progress[self.slot])
            # the limit counts from the moment a worker took the solve (waiting for a free
            # or freshly started worker does not count)
            t0 = started[self.slot] if started is not None and self.slot >= 0 else 0.0
            t0 = t0 if t0 > 0 else time.time()
            if time.time() > t0 + limit + self.grace and not timed_out:
                timed_out = True
                # kill its own worker only: the others' solves are resubmitted
                pid = worker_pid[self.slot] if worker_pid is not None else 0
                if not (pid and self.pool.kill_worker(ex, pid)):
                    self.pool.kill_workers(ex)
        pid = None
        if worker_pid is not None and self.slot >= 0:
            pid = worker_pid[self.slot]
        try:
            return ex, fut.result(), timed_out, pid
        except (BrokenProcessPool, asyncio.CancelledError):
            return ex, None, timed_out, pid

    # -- tab jobs (Diagnostics, Sweep) ------------------------------------------
    async def run_job(self, fn, *args, lane=None):
        """Run ``fn(*args)`` in a worker as this session's job and return its value.

        The one way the page's tabs use the workers.  A job is

        - counted with the solves against `GEARCORE_MAX_QUEUED` (waits for room like a
          solve, then "busy");
        - given its share: at most one job of this session in the pool, and tab jobs
          together leave one worker to the interactive solves (`SolverPool.jobs_full`);
        - refused before it starts if one steady run of its parameters (``args[0]``, a
          parameter dict) needs more than `JOB_STEP_BUDGET` steps;
        - time-limited (`job_seconds`): stopped in the worker at its limit, its worker
          killed if it does not answer `grace` seconds later;
        - cancelled when a newer job of the same `lane` (default: the module of `fn`,
          i.e. the tab) is asked for, or when the page closes.

        Raises ValueError (a message for the user: refused, timed out, bad input),
        `gearcore.SimulationError`, `JobCancelled` (superseded or closed: nobody waits),
        or RuntimeError (the worker failed).
        """
        import gearcore

        lane = lane or getattr(fn, "__module__", "job")
        self._job_gen += 1
        gen = self._job_gen
        older = self._job_lanes.get(lane)
        self._job_lanes[lane] = gen
        if older is not None:
            self._cancel_job(older)
        if self._closed:
            raise JobCancelled("the page closed")
        if args and isinstance(args[0], dict):
            refusal = cost_message(args[0], "steady", JOB_STEP_BUDGET,
                                   "One steady run of this job")
            if refusal:
                raise ValueError(refusal)
        pool = self.pool

        def superseded():
            return self._closed or self._job_lanes.get(lane) != gen

        end = time.monotonic() + self.busy_wait
        while self._job_running > 0 or pool.busy() or pool.jobs_full():
            if superseded():
                raise JobCancelled("superseded")
            if time.monotonic() > end:
                raise ValueError(BUSY_MESSAGE)
            await asyncio.sleep(BUSY_POLL_SECONDS)
        if superseded():
            raise JobCancelled("superseded")
        limit = self.job_seconds
        self._job_running += 1
        try:
            ex, cfut = pool.submit_job(self.slot, gen, fn, args, limit)
            fut = asyncio.wrap_future(cfut, loop=self.loop)
            killed = False
            while True:
                done, _ = await asyncio.wait({fut}, timeout=0.2)
                if done:
                    break
                if superseded():
                    self._cancel_job(gen)
                t0 = pool.job_started[self.slot] if self.slot >= 0 else 0.0
                t0 = t0 if t0 > 0 else time.time()
                if time.time() > t0 + limit + self.grace and not killed:
                    killed = True  # silent in compiled code: kill its own worker
                    pid = pool.job_pid[self.slot] if self.slot >= 0 else 0
                    if not (pid and pool.kill_worker(ex, pid)):
                        pool.kill_workers(ex)
            try:
                out = fut.result()
            except (BrokenProcessPool, asyncio.CancelledError):
                await asyncio.to_thread(pool.rebuild, ex)
                if superseded():
                    raise JobCancelled("superseded") from None
                if killed:
                    raise ValueError(f"the job did not answer within {limit + self.grace:g} s "
                                     "and its worker was restarted") from None
                raise RuntimeError("the worker process stopped") from None
        finally:
            self._job_running -= 1
            if self._closed and self._inflight is None and self._job_running == 0:
                self._free_slot()
        status = out.get("status")
        if status == "ok":
            return out["value"]
        if status == "cancelled":
            raise JobCancelled("superseded")
        kind = out.get("kind")
        if kind == "solver":
            raise gearcore.SimulationError("solver", float("nan"), out["message"])
        if kind in ("input", "time"):
            raise ValueError(out["message"])
        raise RuntimeError(out["message"])

    def _cancel_job(self, generation):
        if self.slot >= 0:
            self.pool.job_cancel[self.slot] = max(self.pool.job_cancel[self.slot], generation)

    def close(self):
        """The session ended: stop its solves, free its slot, drop its callbacks.

        The slot is freed once the solve in flight (cancelled here) has ended, so
        a new session cannot inherit it while a worker still writes to it.  The
        memory of the closed page is handed back a moment later
        (`release_memory`, at most once every `RELEASE_INTERVAL` seconds).
        """
        if self._closed:
            return
        self._closed = True
        self._pending = None
        # the callbacks hold the session's state and views: let them go
        self.on_result = self.on_error = self.on_progress = _noop
        getattr(self.pool, "close_session", _noop)()
        self._cancel_job(2**62)  # its tab jobs stop at their next check
        if self._inflight is None and self._job_running == 0:
            self._free_slot()
        else:
            self._cancel(2**62)
        loop = self._loop
        _release_memory_soon(None if loop is None or loop.is_closed() else loop)

    def _free_slot(self):
        if self.slot >= 0:
            self.pool.release_slot(self.slot)
            self.slot = -1
