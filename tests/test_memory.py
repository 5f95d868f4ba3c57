"""app/memory.py: the memory of closed pages handed back to the system, once, shortly after.

`SessionRunner.close` drops the session's callbacks and asks for one release a
moment later (`release_memory_soon`); several closes share it, and releases are at
most one per `RELEASE_INTERVAL`.
"""

from __future__ import annotations

import asyncio
import time

import pytest

from app import memory
from app.memory import release_memory
from app.runner import SessionRunner, _noop


class NoPool:
    """A pool without processes or shared arrays (the runner only takes and frees a slot)."""

    def acquire_slot(self):
        return -1

    def release_slot(self, slot):
        pass


@pytest.fixture
def releases(monkeypatch):
    """Count `release_memory` calls; a short delay; no release in the last interval."""
    calls = []
    monkeypatch.setattr(memory, "release_memory", lambda force=False: calls.append(force))
    monkeypatch.setattr(memory, "RELEASE_DELAY", 0.05)
    monkeypatch.setattr(memory, "_last_release", -1e9)
    monkeypatch.setattr(memory, "_release_due", None)
    return calls


def test_closing_sessions_releases_memory_once_shortly_after(releases):
    async def main():
        pool = NoPool()
        loop = asyncio.get_running_loop()
        runners = [SessionRunner(pool, print, print, loop=loop) for _ in range(5)]
        for r in runners:
            r.close()
            assert r.on_result is _noop and r.on_error is _noop  # state let go
        assert releases == []  # not in the close itself: the page is dropped after it
        await asyncio.sleep(0.3)
        assert len(releases) == 1  # five closes, one release

    asyncio.run(main())


def test_release_memory_runs_at_most_once_per_interval(monkeypatch):
    monkeypatch.setattr(memory, "_last_release", -1e9)
    t0 = time.perf_counter()
    assert release_memory() is True
    assert release_memory() is False  # too soon
    assert release_memory(force=True) is True
    assert time.perf_counter() - t0 < 5.0
