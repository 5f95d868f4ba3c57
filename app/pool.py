"""The server's solver processes, shared by every session, and its result cache.

`SolverPool` is a `concurrent.futures.ProcessPoolExecutor` with an explicit
start method (spawn by default, ``$GEARCORE_START_METHOD`` to change it) whose
workers load the compiled kernel in their initializer (`app.jobs.init_worker`),
so the first user does not wait for compilation.  Shared arrays, one slot per
session, carry the cancellation marks, the progress and who runs what between the
server and the workers without a manager process (`app.jobs` describes them).

A worker that dies (killed, out of memory, a crash in compiled code) breaks the
executor: every solve in it fails with `BrokenProcessPool`, and the executor
terminates its other workers.  Whoever notices first builds and warms a new one
(`SolverPool.rebuild`), noting which workers ended on their own (an exit code
other than the executor's SIGTERM); each session then decides for itself what to
tell its user (`app.runner`).
"""

from __future__ import annotations

import multiprocessing
import os
import shutil
import signal
import tempfile
import threading
import weakref
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

from . import jobs
from .cache import ResultCache
from .settings import MAX_QUEUED_PER_WORKER, START_METHOD, WORKERS

__all__ = ["SolverPool", "get_pool", "N_SLOTS"]

#: Sessions that can have a slot in the shared arrays at once (more still work, without
#: progress or cancellation).
N_SLOTS = 1024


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
        # large answers come through files here (app.jobs.Spilled); removed at shutdown
        self.spill_dir = tempfile.mkdtemp(prefix="gearcore-answers-")

    # -- life cycle --------------------------------------------------------
    def start(self):
        """Create and warm the workers (returns at once; warm-up runs in them)."""
        with self._lock:
            self.closed = False
            if self._executor is None:
                self._build()
        return self

    def _build(self):
        os.makedirs(self.spill_dir, exist_ok=True)  # again after a shutdown
        barrier = self.ctx.Barrier(self.workers)
        ex = ProcessPoolExecutor(max_workers=self.workers, mp_context=self.ctx,
                                 initializer=jobs.init_worker,
                                 initargs=(self.cancel, self.progress, self.started,
                                           self.worker_pid, barrier,
                                           (self.job_cancel, self.job_started, self.job_pid),
                                           self.spill_dir))
        self._warm_futures = [ex.submit(jobs.warm) for _ in range(self.workers)]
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
        # answers still on their way there are dropped (their worker falls back to the pipe)
        shutil.rmtree(self.spill_dir, ignore_errors=True)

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
        """Start one tab job (`app.jobs.run_job`); returns (executor, concurrent future)."""
        if slot >= 0:
            self.job_started[slot] = 0.0
            self.job_pid[slot] = 0
        with self._lock:
            if self.closed:
                raise RuntimeError("the server is stopping")
            self._jobs += 1
        try:
            ex, fut = self._send(jobs.run_job, slot, generation, fn, args, max_seconds)
        except BaseException:
            with self._lock:
                self._jobs -= 1
            raise

        def done(_):
            with self._lock:
                self._jobs -= 1

        fut.add_done_callback(done)
        return ex, fut

    def submit(self, slot, generation, params, scenario, max_seconds):
        """Start one solve (`app.jobs.solve`); returns (executor, concurrent future)."""
        if slot >= 0:
            self.started[slot] = 0.0
            self.worker_pid[slot] = 0
        self.submits += 1
        return self._send(jobs.solve, slot, generation, params, scenario, max_seconds)

    def _send(self, fn, *args):
        """Submit ``fn(*args)``, counted in the queue (on a new executor if this one broke)."""
        ex = self.executor()
        try:
            fut = ex.submit(fn, *args)
        except (BrokenProcessPool, RuntimeError):
            self.rebuild(ex)
            ex = self.executor()
            fut = ex.submit(fn, *args)
        with self._lock:
            self._queued += 1

        def done(_):
            with self._lock:
                self._queued -= 1

        fut.add_done_callback(done)
        return ex, fut


_POOL = None
_POOL_LOCK = threading.Lock()


def get_pool():
    """The server's pool (created and started on first use)."""
    global _POOL
    with _POOL_LOCK:
        if _POOL is None:
            _POOL = SolverPool().start()
        return _POOL


def shutdown_pool():
    """Stop the server's pool, if it was started (the server is stopping)."""
    if _POOL is not None:
        _POOL.shutdown()
