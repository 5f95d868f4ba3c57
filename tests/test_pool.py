"""app/pool.py with real workers: faults survived (a killed or frozen solver process, a
solve past its time limit, a restarted server; issue 6, item 4) and the tab jobs' limits.

The dashboard's sessions are driven here without a browser, wired the way
app/views.py wires them: a `DashboardState` whose requests go to a
`SessionRunner`, whose answers go back to `state.accept` / `state.fail`, all on
one asyncio loop, with one shared `SolverPool` of two spawned workers.  Which
worker runs a solve is found from the processes' CPU time, and that worker
alone gets the signal.
"""

from __future__ import annotations

import asyncio
import os
import signal
import time
from pathlib import Path

import pytest

import gearcore
from app.pool import SolverPool
from app.runner import CRASH_MESSAGE, JobCancelled, SessionRunner
from app.state import DashboardState, Run
from gearcore import GearboxParams

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow

#: A full run of about a second or two on this machine with few output samples: long
#: enough to be caught in the middle.
LONG = dict(t_runup=10.0, t_free=10.0, t_ramp=10.0, t_const=10.0, samples_per_mesh=8)
#: A full run of about three seconds (a stiffer mesh: more steps): long enough to still be
#: running while the other sessions' runs are started and their workers found.
SLOW = dict(LONG, C=2e10)
TIMEOUT = 120.0  # upper bound on any wait here [s]


class Session:
    """One browser session without the browser: state -> runner -> state."""

    def __init__(self, pool, loop, **runner_kw):
        self.runner = SessionRunner(pool, on_result=self._result, on_error=self._error,
                                           loop=loop, **runner_kw)
        self.state = DashboardState(submit=self.runner.submit)
        self.results, self.errors = [], []

    def _result(self, gen, scenario, out):
        self.results.append(gen)
        self.state.accept(Run(gen, scenario, out.signals, out.meta, out.params_dict()))

    def _error(self, gen, text):
        self.errors.append((gen, text))
        self.state.fail(gen, text)

    async def settle(self, timeout=TIMEOUT):
        """Wait until every request has been answered (a result or a failure)."""
        end = time.monotonic() + timeout
        while self.state.busy or self.runner.inflight is not None:
            assert time.monotonic() < end, "no answer in time"
            await asyncio.sleep(0.02)

    async def running(self, timeout=TIMEOUT):
        """Wait until the full run in flight is under way (between 2 % and 80 % done)."""
        await asyncio.sleep(0.05)  # the runner resets the progress when the solve starts
        end = time.monotonic() + timeout
        while True:
            req = self.runner.inflight
            assert req is not None and req.scenario == "full", "the run ended before it was caught"
            fraction = self.runner.pool.progress[self.runner.slot]
            if 0.02 < fraction < 0.8:
                return
            assert fraction < 0.8, "the run was too short to catch"
            assert time.monotonic() < end, "the run did not start"
            await asyncio.sleep(0.01)

    def close(self):
        self.runner.close()


def cpu_seconds(pid):
    """User + system CPU time of a process. [s]"""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


async def busy_worker(pool, exclude=(), window=0.4):
    """The pid of the worker running a solve: by far the most CPU time in `window`.

    The machine may be shared, so "busy" is relative: at least 50 ms of CPU and three
    times as much as any other worker outside `exclude`.
    """
    pids = [p for p in pool.pids() if p not in exclude]
    before = {p: cpu_seconds(p) for p in pids}
    await asyncio.sleep(window)
    used = sorted(((cpu_seconds(p) - before[p], p) for p in pids), reverse=True)
    top, pid = used[0]
    rest = max((u for u, _ in used[1:]), default=0.0)
    assert top >= 0.05 and top >= 3 * rest, f"no single busy worker: CPU seconds {used}"
    return pid


async def quiet(pool, timeout=TIMEOUT, window=0.3):
    """Wait until no worker burns CPU (e.g. still loading the kernel after a start)."""
    end = time.monotonic() + timeout
    while True:
        pids = pool.pids()
        before = {p: cpu_seconds(p) for p in pids}
        await asyncio.sleep(window)
        if all(cpu_seconds(p) - before[p] < 0.1 * window for p in pids):
            return
        assert time.monotonic() < end, "the workers never went quiet"


def alive(pid):
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] not in ("Z", "X")


@pytest.fixture
def pool():
    """A new pool per test, so no solve left over from another test is in the way."""
    p = SolverPool(workers=2, start_method="spawn", cache_mb=0)  # each job runs: no answer from the cache
    p.wait_ready(timeout=300)
    yield p
    p.kill_workers()
    p.shutdown()


async def _two_sessions_with_plots(pool, **runner_kw):
    loop = asyncio.get_running_loop()
    a, b = Session(pool, loop, **runner_kw), Session(pool, loop, **runner_kw)
    for s in (a, b):
        s.state.request()
    for s in (a, b):
        await s.settle()
        assert s.state.run is not None and not s.errors, s.errors
    await quiet(pool)
    return a, b


def test_sigkill_mid_solve_leaves_a_message_there_and_the_pool_whole(pool):
    async def main():
        a, b = await _two_sessions_with_plots(pool)
        restarts = pool.restarts
        a.state.set_params(**LONG)
        await a.settle()
        last_good = a.state.run
        a.state.scenario = "full"
        await a.running()
        victim = await busy_worker(pool)
        os.kill(victim, signal.SIGKILL)
        await a.settle()

        # that session: a plain message; its settings and its last plots are kept
        assert a.state.message and a.state.message_kind == "danger"
        assert "Traceback" not in a.state.message
        assert a.errors and a.errors[-1][1] == a.state.message
        assert a.state.scenario == "full"
        assert all(a.state.values[k] == v for k, v in LONG.items())
        assert a.state.run is last_good

        # the pool is whole again: as many workers as before, all new and alive
        assert pool.restarts == restarts + 1
        pids = pool.pids()
        assert len(pids) == pool.workers and victim not in pids
        assert all(alive(p) for p in pids)

        # the other session saw nothing and goes on
        assert not b.errors and not b.state.message
        b.state.set_params(C_s=80.0)
        await b.settle()
        assert not b.errors and b.state.run.params["C_s"] == 80.0

        # and the next change in the first session works, clearing the message
        a.state.set_params(C_s=60.0)
        await a.settle()
        assert a.state.run is not last_good and a.state.run.scenario == "full"
        assert a.state.run.params["C_s"] == 60.0
        assert not a.state.message
        a.close()
        b.close()

    asyncio.run(main())


def test_sigkill_of_one_solve_spares_another_sessions_solve_in_flight(pool):
    async def main():
        a, b = await _two_sessions_with_plots(pool)
        a.state.set_params(**SLOW)
        b.state.set_params(**{**SLOW, "C_s": 70.0})  # other values: no answer from the cache
        for s in (a, b):
            await s.settle()
        a.state.scenario = "full"
        await a.running()
        victim = await busy_worker(pool)
        b.state.scenario = "full"
        await b.running()
        await busy_worker(pool, exclude=(victim,))  # b's solve runs on the other worker
        os.kill(victim, signal.SIGKILL)
        await a.settle()
        await b.settle()
        assert a.state.message and a.state.message_kind == "danger"
        assert a.errors[-1][1] == CRASH_MESSAGE
        assert not a.runner.resubmitted  # its own worker died: no second try
        # the other session's solve was sent again to the new pool, without a word
        assert not b.errors, b.errors
        assert b.runner.resubmitted == [b.state.generation]
        assert b.state.run.scenario == "full" and not b.state.message
        assert b.state.run.generation == b.state.generation
        assert pool.restarts == 1
        a.close()
        b.close()

    asyncio.run(main())


def test_sigkill_resubmits_a_solve_that_was_only_queued(pool):
    async def main():
        loop = asyncio.get_running_loop()
        a, b, c = (Session(pool, loop) for _ in range(3))
        a.state.set_params(**SLOW)
        b.state.set_params(**{**SLOW, "C_s": 70.0})  # other values: no answer from the cache
        c.state.set_params(**{**SLOW, "C_s": 90.0})
        for s in (a, b, c):
            await s.settle()
        await quiet(pool)
        a.state.scenario = "full"
        await a.running()
        victim = await busy_worker(pool)
        b.state.scenario = "full"
        await b.running()
        c.state.scenario = "full"  # both workers are busy: this one waits in the queue
        await asyncio.sleep(0.2)
        assert pool.worker_pid[c.runner.slot] == 0, "c's solve started: no worker was busy"
        os.kill(victim, signal.SIGKILL)
        for s in (a, b, c):
            await s.settle()
        assert a.errors and a.errors[-1][1] == CRASH_MESSAGE
        for s in (b, c):
            assert not s.errors, s.errors
            assert s.runner.resubmitted == [s.state.generation]
            assert s.state.run.scenario == "full" and not s.state.message
        for s in (a, b, c):
            s.close()

    asyncio.run(main())


def test_a_frozen_worker_past_its_limit_spares_another_sessions_solve(pool):
    limit, grace = 1.5, 0.5  # a's worker is killed 2 s after it took the solve

    async def main():
        loop = asyncio.get_running_loop()
        a = Session(pool, loop, max_seconds={"steady": limit, "full": limit}, grace=grace)
        b = Session(pool, loop)
        a.state.set_params(**LONG)
        b.state.set_params(**{**SLOW, "C_s": 70.0})  # still running when a's worker is killed
        for s in (a, b):
            await s.settle()
        await quiet(pool)
        a.state.scenario = "full"
        await a.running()
        frozen = await busy_worker(pool, window=0.2)
        os.kill(frozen, signal.SIGSTOP)  # alive but silent: only the time limit can help
        b.state.scenario = "full"
        await b.running()
        try:
            await a.settle(timeout=limit + grace + 30)
        finally:
            if alive(frozen):
                os.kill(frozen, signal.SIGKILL)
        assert "did not answer" in a.state.message, a.state.message
        await b.settle()
        assert not b.errors, b.errors
        assert b.runner.resubmitted == [b.state.generation]
        assert b.state.run.scenario == "full" and not b.state.message
        a.close()
        b.close()

    asyncio.run(main())


def test_a_frozen_worker_is_killed_after_the_time_limit(pool):
    limit, grace = 3.0, 1.0

    async def main():
        loop = asyncio.get_running_loop()
        s = Session(pool, loop, max_seconds={"steady": limit, "full": limit}, grace=grace)
        s.state.set_params(**LONG)
        await s.settle()
        await quiet(pool)
        last_good = s.state.run
        restarts = pool.restarts
        s.state.scenario = "full"
        await s.running()
        frozen = await busy_worker(pool, window=0.2)
        os.kill(frozen, signal.SIGSTOP)  # alive but silent: only the time limit can help
        t0 = time.monotonic()
        try:
            await s.settle(timeout=limit + grace + 30)
        finally:
            if alive(frozen):
                os.kill(frozen, signal.SIGKILL)
        waited = time.monotonic() - t0
        assert waited <= limit + grace + 5.0, waited
        assert "did not answer" in s.state.message, s.state.message
        assert s.state.run is last_good and s.state.scenario == "full"
        assert pool.restarts == restarts + 1 and not alive(frozen)
        # a shorter run goes through on the new workers.  A solve's deadline counts from
        # its submission, so with this test's 4 s limit the new workers are let load the
        # kernel first (seconds on a busy machine; the app's limits are 10-60 s + 15 s).
        await asyncio.to_thread(pool.wait_ready)
        await quiet(pool)
        s.state.set_params(t_runup=0.2, t_free=0.1, t_ramp=0.1, t_const=0.1)
        await s.settle()
        assert s.state.run is not last_good and not s.state.message
        s.close()

    asyncio.run(main())


def test_a_solve_past_its_limit_stops_with_a_message(pool):
    limit = 0.2

    async def main():
        loop = asyncio.get_running_loop()
        s = Session(pool, loop, max_seconds={"steady": limit, "full": limit}, grace=5.0)
        s.state.request()
        await s.settle()
        first = s.state.run
        restarts = pool.restarts
        t0 = time.monotonic()
        # one request: seconds of work, against a 0.2 s limit
        s.state.replace_params(GearboxParams(**{**LONG, "samples_per_mesh": 128}), scenario="full")
        await s.settle()
        waited = time.monotonic() - t0
        assert "wall time" in s.state.message, s.state.message
        assert waited < limit + 2.0, waited
        assert s.state.run is first
        assert pool.restarts == restarts  # the worker stopped by itself
        s.close()

    asyncio.run(main())


def test_a_restarted_server_restores_everything_from_the_link():
    before = DashboardState()
    before.set_params(C_s=12.5, l_um=40.0, z1=23, faults=[{"kind": "broken", "tooth": 4}])
    before.scenario = "full"
    before.x_unit = "T"
    link = before.query()
    after = DashboardState()  # a new server process knows nothing but the link
    assert after.apply_query(link) == []
    assert after.values == before.values
    assert (after.scenario, after.x_unit) == ("full", "T")


# ---------------------------------------------------------------------------
# Tab jobs (Diagnostics, Sweep) through the session's runner (issue 16, item 3)
# ---------------------------------------------------------------------------
def _job_params(**kw):
    return GearboxParams(**{**SLOW, **kw}).to_dict()


async def _job_started(pool, runner, timeout=TIMEOUT):
    end = time.monotonic() + timeout
    while pool.job_started[runner.slot] <= 0:
        assert time.monotonic() < end, "the job never started"
        await asyncio.sleep(0.02)


def test_a_job_is_counted_and_answers_through_the_runner(pool):
    async def main():
        s = Session(pool, asyncio.get_running_loop())
        task = asyncio.ensure_future(s.runner.run_job(gearcore.simulate, _job_params(), "full"))
        await _job_started(pool, s.runner)
        assert pool._queued == 1 and pool._jobs == 1  # counted with the solves
        r = await task
        assert r.meta["scenario"] == "full" and len(r) > 1000
        assert pool._queued == 0 and pool._jobs == 0
        s.close()

    asyncio.run(main())


def test_a_job_past_its_time_limit_is_stopped_in_its_worker(pool):
    async def main():
        s = Session(pool, asyncio.get_running_loop())
        s.runner.job_seconds = 0.5
        pids = set(pool.pids())
        t0 = time.monotonic()
        with pytest.raises(ValueError, match="limit of 0.5 s"):
            await s.runner.run_job(gearcore.simulate, _job_params(), "full")
        assert time.monotonic() - t0 < 3.0  # stopped by its alarm, not after the grace period
        assert set(pool.pids()) == pids  # no worker was killed for it
        s.close()

    asyncio.run(main())


def test_a_newer_job_of_the_same_tab_cancels_the_older(pool):
    async def main():
        s = Session(pool, asyncio.get_running_loop())
        first = asyncio.ensure_future(s.runner.run_job(gearcore.simulate, _job_params(), "full"))
        await _job_started(pool, s.runner)
        t0 = time.monotonic()
        second = asyncio.ensure_future(s.runner.run_job(
            gearcore.simulate, _job_params(settle_mesh=3, show_mesh=3), "steady"))
        with pytest.raises(JobCancelled):
            await first
        assert time.monotonic() - t0 < 2.0
        r = await second
        assert r.meta["scenario"] == "steady"
        s.close()

    asyncio.run(main())


def test_closing_the_page_stops_its_job_and_frees_the_worker(pool):
    async def main():
        s = Session(pool, asyncio.get_running_loop())
        task = asyncio.ensure_future(s.runner.run_job(gearcore.simulate, _job_params(), "full"))
        await _job_started(pool, s.runner)
        pid = await busy_worker(pool)
        s.close()
        with pytest.raises(JobCancelled):
            await asyncio.wait_for(task, 5.0)
        await quiet(pool, timeout=3.0)  # the worker is idle again, and alive
        assert alive(pid) and pool._jobs == 0

    asyncio.run(main())


def test_jobs_leave_a_worker_to_the_interactive_solves(pool):
    """Two pages start a long job each: one waits for the other, and a third page's
    steady solve answers at once beside them (2 workers: jobs take at most 1)."""
    async def main():
        loop = asyncio.get_running_loop()
        a, b, c = (Session(pool, loop) for _ in range(3))
        ja = asyncio.ensure_future(a.runner.run_job(gearcore.simulate, _job_params(), "full"))
        await _job_started(pool, a.runner)
        jb = asyncio.ensure_future(b.runner.run_job(gearcore.simulate, _job_params(), "full"))
        await asyncio.sleep(0.5)
        assert pool.job_started[b.runner.slot] <= 0 and pool._jobs == 1  # b waits its turn
        t0 = time.monotonic()
        c.state.request()
        await c.settle()
        assert c.state.run is not None and time.monotonic() - t0 < 2.0
        await asyncio.gather(ja, jb)
        for s in (a, b, c):
            s.close()

    asyncio.run(main())


def test_a_job_refused_before_it_starts_when_its_runs_would_be_too_stiff(pool):
    async def main():
        s = Session(pool, asyncio.get_running_loop())
        stiff = GearboxParams(I_1p=1e-6, I_2p=1e-6).to_dict()
        submits = pool.submits
        with pytest.raises(ValueError, match="solver steps"):
            await s.runner.run_job(gearcore.simulate, stiff, "steady")
        assert pool._jobs == 0 and pool.submits == submits
        s.close()

    asyncio.run(main())


def test_shutdown_stops_workers_in_the_middle_of_a_job_at_once(pool):
    async def main():
        s = Session(pool, asyncio.get_running_loop())
        task = asyncio.ensure_future(s.runner.run_job(gearcore.simulate, _job_params(), "full"))
        await _job_started(pool, s.runner)
        pids = pool.pids()
        t0 = time.monotonic()
        pool.shutdown()
        while any(alive(p) for p in pids):
            assert time.monotonic() - t0 < 3.0, "a worker outlived the shutdown"
            await asyncio.sleep(0.05)
        with pytest.raises(Exception):
            await asyncio.wait_for(task, 10.0)

    asyncio.run(main())


# ---------------------------------------------------------------------------
# The cost of a run, estimated before it starts (issue 16, item 4)
# ---------------------------------------------------------------------------
def test_a_stiff_in_range_run_is_refused_before_it_takes_a_worker(pool):
    async def main():
        s = Session(pool, asyncio.get_running_loop())
        s.state.set_params(I_1p=1e-6, I_2p=1e-6)  # in range, fastest mode 1.7 MHz
        submits = pool.submits
        t0 = time.monotonic()
        await s.settle()
        assert time.monotonic() - t0 < 1.0 and pool.submits == submits
        (gen, text), = s.errors
        for part in ("solver steps", "allowed: at most 5,000,000", "I_1p", "C"):
            assert part in text
        assert s.state.message == text and s.state.values["I_1p"] == 1e-6  # settings kept
        s.close()

    asyncio.run(main())
