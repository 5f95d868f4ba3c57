"""`app.views.Trailing`: the trailing debounce (with a longest wait) of the readouts and the URL.

A fake document runs the timeout callbacks on a fake clock, so the schedule is
checked exactly: a call once the pokes pause for `quiet`, and at least every
`max_wait` while they go on.
"""

import heapq

import pytest

pytest.importorskip("panel")
from app import views  # noqa: E402


class FakeClock:
    def __init__(self):
        self.now = 0.0
        self.queue = []  # (due, seq, fn)
        self.seq = 0

    def monotonic(self):
        return self.now

    def add_timeout_callback(self, fn, ms):
        self.seq += 1
        heapq.heappush(self.queue, (self.now + ms / 1000, self.seq, fn))

    def run_until(self, t):
        while self.queue and self.queue[0][0] <= t:
            due, _, fn = heapq.heappop(self.queue)
            self.now = due
            fn()
        self.now = t


@pytest.fixture()
def clock(monkeypatch):
    c = FakeClock()
    monkeypatch.setattr(views.time, "monotonic", c.monotonic)
    return c


def test_a_single_poke_calls_once_after_the_quiet_time(clock):
    calls = []
    tr = views.Trailing(clock, lambda: calls.append(clock.now), quiet_ms=250, max_ms=1000)
    tr.poke()
    clock.run_until(0.249)
    assert calls == []
    clock.run_until(5.0)
    assert calls == [pytest.approx(0.25)]
    assert not tr.waiting


def test_a_series_calls_once_after_its_last_poke(clock):
    calls = []
    tr = views.Trailing(clock, lambda: calls.append(clock.now), quiet_ms=250, max_ms=1000)
    for k in range(5):  # a poke every 150 ms: never quiet for 250 ms until the last
        clock.run_until(0.15 * k)
        tr.poke()
    clock.run_until(5.0)
    assert calls == [pytest.approx(0.6 + 0.25)]


def test_a_long_series_still_calls_at_least_every_max_wait(clock):
    calls = []
    tr = views.Trailing(clock, lambda: calls.append(clock.now), quiet_ms=250, max_ms=1000)
    pokes = [0.1 * k for k in range(40)]  # 100 ms apart for 3.9 s: never quiet
    for t in pokes:
        clock.run_until(t)
        tr.poke()
    clock.run_until(10.0)
    assert len(calls) == 4  # at 1, 2 and 3 s, then 1 s after the series' next first poke
    # no poke waits longer than max_wait for the call that follows it
    for t in pokes:
        assert min(c for c in calls if c >= t - 1e-9) <= t + 1.0 + 1e-9
    assert calls[-1] == pytest.approx(3.1 + 1.0)
