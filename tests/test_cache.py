"""The server-wide result cache (app/cache.py), alone and behind the session runner.

Identical parameters are served from a result cache: a class at the defaults and
the presets asks for the same runs.  The cache (`ResultCache`, one per
`SolverPool`) is keyed by the canonical JSON of the parameters and the scenario,
keeps only successful answers, is bounded by the bytes of their signal arrays
(``$GEARCORE_CACHE_MB``, 0 turns it off) and answers a hit without the pool,
marked ``meta["cached"]``.

Most tests use a pool that solves in this process at once (`InlinePool`); the
last ones use a real pool of spawned workers, wired like tests/test_pool.py.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import time

import numpy as np
import pytest

from app.cache import ResultCache
from app.jobs import Failure, solve
from app.pool import SolverPool
from app.runner import BUSY_MESSAGE, SessionRunner
from app.settings import CACHE_MB
from app.state import DashboardState, Request, Run
from gearcore import Result
from gearcore.model.result import SIGNALS

#: A short steady run (two mesh periods shown, none to settle).
QUICK = {"show_mesh": 2, "settle_mesh": 0}


def answer(n=100, **meta):
    """A worker's Result with two signals of `n` float64 samples (16 n bytes; the others empty)."""
    signals = {name: np.empty(0) for name in SIGNALS}
    signals.update(t=np.linspace(0.0, 1.0, n), Kd=np.ones(n))
    return Result(signals, {"N": 0.5, "solver": {"wall_time_s": 0.01}, **meta},
                  {"C_s": 50.0, "faults": [{"kind": "broken", "tooth": 1}]})


class InlinePool:
    """A pool without processes: each submit solves at once in this process, and is counted."""

    def __init__(self, cache_mb=None):
        self.cache = ResultCache(cache_mb)
        self.submits = 0

    def acquire_slot(self):
        return -1  # no shared arrays: no progress, no cancellation

    def release_slot(self, slot):
        pass

    def busy(self):
        return False

    def submit(self, slot, generation, params, scenario, max_seconds):
        self.submits += 1
        fut = concurrent.futures.Future()
        fut.set_result(solve(slot, generation, params, scenario, max_seconds))
        return None, fut

    def rebuild(self, ex):
        pass

    def kill_workers(self, ex=None):
        pass


class Recorder:
    """A runner's callbacks, kept."""

    def __init__(self):
        self.results, self.errors = [], []
        self.event = asyncio.Event()

    def on_result(self, gen, scenario, out):
        self.results.append((gen, scenario, out))
        self.event.set()

    def on_error(self, gen, text):
        self.errors.append((gen, text))
        self.event.set()

    async def next(self, timeout=60.0):
        await asyncio.wait_for(self.event.wait(), timeout)
        self.event.clear()


def run_requests(pool, requests):
    """Send requests to one runner one after the other; returns the Recorder."""

    async def main():
        rec = Recorder()
        r = SessionRunner(pool, rec.on_result, rec.on_error, loop=asyncio.get_running_loop(),
                                 busy_wait=0)
        for req in requests:
            r.submit(req)
            await rec.next()
        r.close()
        return rec

    return asyncio.run(main())


# ---------------------------------------------------------------------------
# ResultCache alone
# ---------------------------------------------------------------------------
def test_cache_key_is_canonical_in_the_parameters_and_names_the_scenario():
    key = ResultCache.key
    assert key({"a": 1.0, "b": [{"y": 1, "x": 2}]}, "steady") == \
        key({"b": [{"x": 2, "y": 1}], "a": 1.0}, "steady")
    assert key({"a": 1.0}, "steady") != key({"a": 1.0}, "full")
    assert key({"a": 1.0}, "steady") != key({"a": 1.5}, "steady")
    assert key({"a": object()}, "steady") is None  # not plain data: not cached


def test_cache_hit_is_a_marked_copy_and_the_stored_answer_stays_as_it_was():
    c = ResultCache(1.0)
    out = answer()
    assert c.put("k", out)
    hit = c.get("k")
    assert hit.meta["cached"] is True and "cached" not in out.meta
    assert hit["Kd"] is out["Kd"]  # the arrays are shared, not copied
    assert not hit["Kd"].flags.writeable  # ... so nobody may change them
    with pytest.raises(ValueError):
        hit["Kd"][0] = 2.0
    # a session changing its own containers changes nothing for the next one
    hit.meta["N"] = -1.0
    hit._signals["extra"] = np.zeros(3)
    hit._params_dict["faults"][0]["tooth"] = 7
    again = c.get("k")
    assert again.meta["N"] == 0.5 and "extra" not in again.signals
    assert again.params_dict()["faults"][0]["tooth"] == 1
    assert (c.hits, c.misses) == (2, 0)
    assert c.get("other") is None and c.misses == 1


def test_cache_keeps_only_successful_answers():
    c = ResultCache(1.0)
    for out in (Failure("cancelled"), Failure("error", "solver", "stopped")):
        assert not c.put("k", out)
    assert c.get("k") is None and len(c) == 0


def test_cache_byte_limit_evicts_the_least_recently_used():
    n = 1000  # 16 kB per answer
    c = ResultCache(3.5 * 16 * n / 1e6)  # room for three
    for k in "abc":
        assert c.put(k, answer(n))
    assert c.nbytes == 3 * 16 * n
    assert c.get("a") is not None  # "a" is now the most recently used: "b" is the oldest
    c.put("d", answer(n))
    assert c.get("b") is None
    assert all(c.get(k) is not None for k in "acd")
    assert len(c) == 3 and c.nbytes == 3 * 16 * n <= c.max_bytes
    # an answer larger than the whole cache is not kept (and evicts nothing)
    assert not c.put("huge", answer(10 * n))
    assert len(c) == 3


def test_cache_size_comes_from_the_environment(monkeypatch):
    monkeypatch.delenv("GEARCORE_CACHE_MB", raising=False)
    assert ResultCache().max_bytes == int(CACHE_MB * 1e6) == 256_000_000
    monkeypatch.setenv("GEARCORE_CACHE_MB", "16")
    assert ResultCache().max_bytes == 16_000_000
    monkeypatch.setenv("GEARCORE_CACHE_MB", "0")
    c = ResultCache()
    assert not c.enabled and not c.put("k", answer()) and c.get("k") is None
    for bad in ("-1", "lots", "nan", "inf"):
        monkeypatch.setenv("GEARCORE_CACHE_MB", bad)
        with pytest.raises(ValueError, match="GEARCORE_CACHE_MB"):
            ResultCache()


# ---------------------------------------------------------------------------
# SessionRunner with the cache
# ---------------------------------------------------------------------------
def test_same_parameters_twice_are_solved_once():
    pool = InlinePool(cache_mb=64)
    rec = run_requests(pool, [Request(1, dict(QUICK), "steady"), Request(2, dict(QUICK), "steady")])
    assert pool.submits == 1
    (g1, _, first), (g2, sc2, second) = rec.results
    assert (g1, g2, sc2) == (1, 2, "steady") and not rec.errors
    assert "cached" not in first.meta and second.meta["cached"] is True
    assert np.array_equal(first["Kd"], second["Kd"])
    assert pool.cache.hits == 1


def test_another_seed_is_a_new_solve():
    pool = InlinePool(cache_mb=64)
    rough = {**QUICK, "r": 0.5}  # random tooth-to-tooth errors, drawn from the seed
    reqs = [Request(1, {**rough, "seed": 1}, "steady"), Request(2, {**rough, "seed": 2}, "steady"),
            Request(3, {**rough, "seed": 1}, "steady")]
    rec = run_requests(pool, reqs)
    assert pool.submits == 2
    outs = [out for _, _, out in rec.results]
    assert [out.meta.get("cached", False) for out in outs] == [False, False, True]
    assert outs[0].meta["tooth_errors_um"] != outs[1].meta["tooth_errors_um"]
    assert outs[2].meta["tooth_errors_um"] == outs[0].meta["tooth_errors_um"]


def test_a_failed_solve_is_not_cached():
    pool = InlinePool(cache_mb=64)
    bad = {**QUICK, "C_s": -5.0}  # refused by GearboxParams in the worker
    rec = run_requests(pool, [Request(1, bad, "steady"), Request(2, dict(bad), "steady")])
    assert pool.submits == 2 and len(rec.errors) == 2 and not rec.results
    assert len(pool.cache) == 0


def test_a_cache_hit_is_served_even_when_the_server_is_busy():
    pool = InlinePool(cache_mb=64)
    run_requests(pool, [Request(1, dict(QUICK), "steady")])
    pool.busy = lambda: True
    rec = run_requests(pool, [Request(2, dict(QUICK), "steady"), Request(3, {**QUICK, "seed": 9}, "steady")])
    assert pool.submits == 1
    assert rec.results[0][2].meta["cached"] is True
    assert rec.errors == [(3, BUSY_MESSAGE)]


def test_cache_off_with_zero_megabytes(monkeypatch):
    monkeypatch.setenv("GEARCORE_CACHE_MB", "0")
    pool = InlinePool()
    rec = run_requests(pool, [Request(1, dict(QUICK), "steady"), Request(2, dict(QUICK), "steady")])
    assert pool.submits == 2
    assert not any(out.meta.get("cached") for _, _, out in rec.results)


# ---------------------------------------------------------------------------
# With real workers
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def pool():
    p = SolverPool(workers=2, start_method="spawn", cache_mb=64)
    p.wait_ready(timeout=300)
    yield p
    p.kill_workers()
    p.shutdown()


class Session:
    """One browser session without the browser: state -> runner -> state (as in test_pool)."""

    def __init__(self, pool, loop):
        self.runner = SessionRunner(pool, on_result=self._result, on_error=self._error,
                                           loop=loop)
        self.state = DashboardState(submit=self.runner.submit)
        self.metas, self.errors = [], []

    def _result(self, gen, scenario, out):
        self.metas.append(out.meta)
        self.state.accept(Run(gen, scenario, out.signals, out.meta, out.params_dict()))

    def _error(self, gen, text):
        self.errors.append((gen, text))
        self.state.fail(gen, text)

    async def settle(self, timeout=120.0):
        end = time.monotonic() + timeout
        while self.state.busy or self.runner.inflight is not None:
            assert time.monotonic() < end, "no answer in time"
            await asyncio.sleep(0.01)


@pytest.mark.slow
def test_a_second_session_at_the_same_values_is_served_without_a_solve(pool):
    async def main():
        loop = asyncio.get_running_loop()
        a, b = Session(pool, loop), Session(pool, loop)
        a.state.set_params(C_s=61.0)
        await a.settle()
        submits = pool.submits
        t0 = time.perf_counter()
        b.state.set_params(C_s=61.0)  # what a asked for: from the cache
        await b.settle()
        assert time.perf_counter() - t0 < 0.5
        assert pool.submits == submits
        assert b.metas[-1]["cached"] is True and "cached" not in a.metas[-1]
        assert b.state.run.params == a.state.run.params and not b.errors
        assert np.array_equal(b.state.run.signals["F"], a.state.run.signals["F"])
        b.state.set_params(seed=7)  # another value: solved
        await b.settle()
        assert pool.submits == submits + 1 and "cached" not in b.metas[-1]
        assert b.state.run.params["seed"] == 7
        for s in (a, b):
            s.runner.close()

    asyncio.run(main())


class SlotPool(InlinePool):
    """An InlinePool that counts open pages as the real pool does (SolverPool's code)."""

    open_session = SolverPool.open_session
    close_session = SolverPool.close_session

    def __init__(self, cache_mb=None):
        super().__init__(cache_mb)
        import threading

        self._lock = threading.Lock()


def test_the_cache_is_emptied_when_the_last_page_closes():
    pool = SlotPool(cache_mb=64)

    async def main():
        loop = asyncio.get_running_loop()
        a, b = Recorder(), Recorder()
        ra = SessionRunner(pool, a.on_result, a.on_error, loop=loop, busy_wait=0)
        rb = SessionRunner(pool, b.on_result, b.on_error, loop=loop, busy_wait=0)
        ra.submit(Request(1, dict(QUICK), "steady"))
        await a.next()
        assert len(pool.cache) == 1
        ra.close()
        assert len(pool.cache) == 1  # another page is still open: the run may serve it
        rb.close()
        assert len(pool.cache) == 0  # no page left: the memory goes back

    asyncio.run(main())
