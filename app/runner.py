"""One session's road to the workers: every solve and every tab job goes through it.

`SessionRunner` coalesces a session's requests: at most one solve in flight and
one pending, always the newest (a newer request replaces the pending one).  A
superseded full run is cancelled; a superseded steady run is short (its own
time limit bounds it) and its answer is still offered to the state, which
draws it only if it is newer than what is shown (see `app.state`).  The tabs'
jobs (`run_job`) take the same road: the cost check, the result cache, the
queue's busy count, a time limit and cancellation.

The answer of a solve travels as the `gearcore.Result` the worker returned (or
the cache kept): ``on_result(generation, scenario, result)``.  The pending request
is sent to the workers before the answer is handed on, so that the next solve runs
while this answer is drawn, sent and painted (a drag's solves follow each other
without the worker waiting for the page).

When the pool breaks (see `app.pool`), each session decides for itself:

- its solve ran on a worker that ended on its own: it is told in plain words
  (`CRASH_MESSAGE`);
- its solve ran on a worker the executor terminated, or only waited in the
  queue: it is resubmitted on the new pool, without a word to the user (once
  for a solve that had started; always for one that had not).

A solve that does not answer within its time limit plus a grace period gets its
own worker killed the same way, and its session the timeout message.  When a
session closes, `close` drops its callbacks and, a moment later, the memory of
closed pages goes back to the system (`app.memory`).
"""

from __future__ import annotations

import asyncio
import time
from concurrent.futures.process import BrokenProcessPool

import gearcore

from .cost import HEAVY_STEPS, JOB_STEP_BUDGET, cost_message, estimate_steps
from .jobs import Failure
from .memory import release_memory_soon
from .settings import BUSY_WAIT_SECONDS

__all__ = ["SessionRunner", "JobCancelled", "BUSY_MESSAGE", "CRASH_MESSAGE", "MAX_SECONDS",
           "GRACE_SECONDS", "JOB_SECONDS", "failure_text"]

#: Wall-time limit given to simulate(max_seconds=...) per scenario. [s]
MAX_SECONDS = {"steady": 10.0, "full": 60.0}
#: Extra time before a silent worker is killed. [s]
GRACE_SECONDS = 15.0
#: Time limit of a tab's job (a diagnosis, a named sweep of a few dozen runs). [s]
JOB_SECONDS = 60.0
#: Times one request is sent to the pool at most (the first try and the resubmissions
#: after another session's solve broke the pool).
MAX_ATTEMPTS = 4
BUSY_POLL_SECONDS = 0.1
BUSY_MESSAGE = ("The server is busy with other solves; try again in a moment. "
                "Your settings are kept.")
CRASH_MESSAGE = ("The solver process stopped unexpectedly and was replaced by a new one. "
                 "Your settings and the last plots are kept; change any value to solve again.")


class JobCancelled(Exception):
    """A tab's job was superseded by a newer one of the same tab, or its page closed."""


def _noop(*args):
    return None


def failure_text(f):
    """The message a session shows for the `Failure` of its solve."""
    if f.kind == "input":
        return f"These parameters cannot be solved: {f.message}"
    if f.kind == "solver":
        return (f"The solver stopped ({f.reason}) at t = {f.t:.4g} s: {f.message}. "
                "Try other values; the last good plots are kept.")
    return f"The solve failed: {f.message}. The last good plots are kept."


def _job_value(out):
    """A job's value, or the exception its `Failure` stands for (raised)."""
    if not isinstance(out, Failure):
        return out
    if out.status == "cancelled":
        raise JobCancelled("superseded")
    if out.kind == "solver":
        raise gearcore.SimulationError("solver", float("nan"), out.message)
    if out.kind in ("input", "time"):
        raise ValueError(out.message)
    raise RuntimeError(out.message)


async def _room(full, superseded, wait):
    """Wait while `full()` for at most `wait` seconds: "ok", "superseded" or "busy"."""
    end = time.monotonic() + wait
    while full():
        if superseded():
            return "superseded"
        if time.monotonic() > end:
            return "busy"
        await asyncio.sleep(BUSY_POLL_SECONDS)
    return "ok"


async def _watch(runner, ex, fut, limit, started, pids, poll, each=_noop):
    """Wait for `fut`; kill its worker once it has run `limit` + the runner's grace seconds
    (counted from when a worker took it, ``started[slot]``).  True if it was killed."""
    slot, pool, killed = runner.slot, runner.pool, False
    while True:
        done, _ = await asyncio.wait({fut}, timeout=poll)
        if done:
            return killed
        each()
        t0 = started[slot] if started is not None and slot >= 0 else 0.0
        t0 = t0 if t0 > 0 else time.time()
        if time.time() > t0 + limit + runner.grace and not killed:
            killed = True  # kill its own worker only: the others' work is resubmitted
            pid = pids[slot] if pids is not None and slot >= 0 else 0
            if not (pid and pool.kill_worker(ex, pid)):
                pool.kill_workers(ex)


def _cache_key(cache, *what, job=False):
    """The cache key of a solve (params, scenario) or a job (fn, args); None: no cache."""
    if cache is None or not cache.enabled:
        return None
    return cache.job_key(*what) if job else cache.key(*what)


class SessionRunner:
    """One session's requests: at most one in flight and one pending, the newest.

    A request whose answer is in the pool's result cache is answered from it
    (still through `on_result`, from the event loop) without a solve.

    Parameters
    ----------
    pool : SolverPool
    on_result, on_error, on_progress : callable
        ``on_result(generation, scenario, gearcore.Result)``, ``on_error(generation,
        message)``, ``on_progress(generation, fraction)``.
    loop : asyncio event loop, optional
        The server's loop (the running one by default).
    max_seconds : dict, optional
        Time limit per scenario [s]; default `MAX_SECONDS`.
    grace : float
        Extra time before a silent worker is killed. [s]
    cache : ResultCache, optional
        Default: the pool's (``pool.cache``; none if the pool has none).
    busy_wait : float, optional
        Wait for room in a full queue before "busy" [s]; default ``$GEARCORE_BUSY_WAIT``.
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

    # -- the session's solves --------------------------------------------------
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
        answer = None
        try:
            answer = await self._solve(req)
        except Exception as exc:  # noqa: BLE001 - never leave the session stuck
            self.on_error(req.generation, f"The solve failed: {type(exc).__name__}: {exc}")
        finally:
            self._inflight = None
            nxt, self._pending = self._pending, None
            if self._closed and self._job_running == 0:
                self._free_slot()  # kept until the solve in flight had ended
            elif nxt is not None:
                self._launch(nxt)  # its solve is sent first: it runs while this one is drawn
        if answer is not None:
            if nxt is not None:
                await asyncio.sleep(0)  # the next request's task reaches the pool first
            self.on_result(req.generation, req.scenario, answer)

    def _superseded(self):
        return self._pending is not None or self._closed

    async def _solve(self, req):
        """The answer (a Result) of `req`, or None once `on_error` has been told why not."""
        gen = req.generation
        key = _cache_key(self.cache, req.params, req.scenario)
        hit = None if key is None else self.cache.get(key)
        if hit is not None:
            return hit
        refusal = cost_message(req.params, req.scenario)
        if refusal:
            self.refused.append(gen)
            self.on_error(gen, refusal)
            return
        try:
            heavy = estimate_steps(req.params, req.scenario)[0] > HEAVY_STEPS
        except (ValueError, TypeError, KeyError):
            heavy = False  # the solve itself gives the parameter's message
        if not (heavy and hasattr(self.pool, "heavy_full")):
            return await self._send(req, key)
        # a fair share: heavy solves (of all pages) leave one worker to everyone else's
        room = await _room(self.pool.heavy_full, self._superseded, self.busy_wait)
        if room != "ok":
            self.on_error(gen, "" if room == "superseded" else BUSY_MESSAGE)
            return
        self.pool.heavy_started(+1)
        try:
            return await self._send(req, key)
        finally:
            self.pool.heavy_started(-1)

    async def _send(self, req, key):
        gen, limit = req.generation, self.max_seconds.get(req.scenario, 60.0)
        # a full queue usually drains within a second or two (a class opening the page
        # at once): wait for room, give way to a newer request, refuse only after a while
        room = await _room(getattr(self.pool, "busy", lambda: False), self._superseded,
                           self.busy_wait)
        if room != "ok":
            self.on_error(gen, "" if room == "superseded" else BUSY_MESSAGE)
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
            if self._superseded():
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
        if isinstance(out, Failure):
            self.on_error(gen, "" if out.status == "cancelled" else failure_text(out))
            return
        if key is not None:
            self.cache.put(key, out)
        return out

    async def _attempt(self, req, limit):
        """Send `req` to the pool once and wait for it.

        Returns (executor, answer, timed_out, pid): `answer` is the worker's Result or
        `Failure`, or None if the pool broke; then `timed_out` says whether this
        session's worker was killed for its time limit, and `pid` is the worker that
        had taken the solve (0: none had, it was still queued; None: unknown).
        """
        gen = req.generation
        if self.slot >= 0:
            self.pool.progress[self.slot] = 0.0
        ex, cfut = self.pool.submit(self.slot, gen, req.params, req.scenario, limit)
        fut = asyncio.wrap_future(cfut, loop=self.loop)
        worker_pid = getattr(self.pool, "worker_pid", None)

        def progress():
            if req.scenario == "full" and self.slot >= 0:
                self.on_progress(gen, self.pool.progress[self.slot])

        # started[slot] is reset to 0 by pool.submit; waiting for a free worker does not count
        timed_out = await _watch(self, ex, fut, limit, getattr(self.pool, "started", None),
                                      worker_pid, 0.1 if req.scenario == "full" else 0.5, progress)
        pid = worker_pid[self.slot] if worker_pid is not None and self.slot >= 0 else None
        try:
            return ex, fut.result(), timed_out, pid
        except (BrokenProcessPool, asyncio.CancelledError):
            return ex, None, timed_out, pid

    # -- tab jobs (Diagnostics, Sweep, Measurement, a link's pinned run) ---------
    async def run_job(self, fn, *args, lane=None):
        """Run ``fn(*args)`` in a worker as this session's job and return its value.

        The one way the page's tabs use the workers.  A job is

        - answered from the result cache if the same job (``fn`` and ``args``, as
          plain data) was answered before;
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
        lane = lane or getattr(fn, "__module__", "job")
        self._job_gen += 1
        gen = self._job_gen
        older = self._job_lanes.get(lane)
        self._job_lanes[lane] = gen
        if older is not None:
            self._cancel_job(older)
        if self._closed:
            raise JobCancelled("the page closed")
        key = _cache_key(self.cache, fn, args, job=True)
        hit = None if key is None else self.cache.get(key)
        if hit is not None:
            return hit
        if args and isinstance(args[0], dict):
            refusal = cost_message(args[0], "steady", JOB_STEP_BUDGET, "One steady run of this job")
            if refusal:
                raise ValueError(refusal)
        pool = self.pool

        def superseded():
            return self._closed or self._job_lanes.get(lane) != gen

        room = await _room(lambda: self._job_running > 0 or pool.busy() or pool.jobs_full(),
                           superseded, self.busy_wait)
        if room == "busy":
            raise ValueError(BUSY_MESSAGE)
        if room == "superseded" or superseded():
            raise JobCancelled("superseded")
        limit = self.job_seconds
        self._job_running += 1
        try:
            ex, cfut = pool.submit_job(self.slot, gen, fn, args, limit)
            fut = asyncio.wrap_future(cfut, loop=self.loop)
            killed = await _watch(self, ex, fut, limit, pool.job_started, pool.job_pid, 0.2,
                                       lambda: superseded() and self._cancel_job(gen))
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
        value = _job_value(out)
        if key is not None:
            self.cache.put(key, value)
        return value

    def _cancel_job(self, generation):
        if self.slot >= 0:
            self.pool.job_cancel[self.slot] = max(self.pool.job_cancel[self.slot], generation)

    def close(self):
        """The session ended: stop its solves, free its slot, drop its callbacks.

        The slot is freed once the solve in flight (cancelled here) has ended, so a new
        session cannot inherit it while a worker still writes to it; the page's memory
        is handed back a moment later (`app.memory.release_memory_soon`).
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
        release_memory_soon(None if loop is None or loop.is_closed() else loop)

    def _free_slot(self):
        if self.slot >= 0:
            self.pool.release_slot(self.slot)
            self.slot = -1
