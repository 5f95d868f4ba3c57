"""The next solve of a drag is sent to the workers before the answer is handed on.

While a slider is dragged the runner holds one request in flight and one pending.
When the one in flight is answered, the pending one goes to the pool first and the
answer is drawn after, so that the worker solves while the page draws (issue 18).
The order of events is the truth here: what the pool was given when the answer
reached the session.
"""

import asyncio

from app.runner import SessionRunner
from app.state import Request

from test_app_state import FakePool, _answer


def test_pending_solve_is_sent_before_the_answer_is_handed_on():
    async def main():
        pool = FakePool()
        seen = []  # at each answer: (its generation, generations the pool had been given)
        r = SessionRunner(pool, lambda g, sc, out: seen.append((g, [j[0] for j in pool.jobs])),
                          lambda g, t: seen.append(("err", g)))
        r.submit(Request(1, {}, "steady"))
        await asyncio.sleep(0.01)
        r.submit(Request(2, {}, "steady"))
        r.submit(Request(3, {}, "steady"))
        _answer(pool.jobs[0][2])
        await asyncio.sleep(0.05)
        # answer 1 reached the session once request 3 (the newest) was with the pool
        assert seen == [(1, [1, 3])]
        _answer(pool.jobs[1][2])
        await asyncio.sleep(0.05)
        assert seen == [(1, [1, 3]), (3, [1, 3])]
        assert r.inflight is None and r.pending is None and r.started == [1, 3]

    asyncio.run(main())


def test_an_answer_from_the_cache_still_comes_after_the_next_is_sent():
    class Cache:
        enabled = True

        def __init__(self):
            self.kept = {}

        def key(self, params, scenario):
            return (tuple(sorted(params.items())), scenario)

        def get(self, key):
            return self.kept.get(key)

        def put(self, key, value):
            self.kept[key] = value

    async def main():
        pool = FakePool()
        cache = Cache()
        seen = []
        r = SessionRunner(pool, lambda g, sc, out: seen.append(g), lambda g, t: seen.append(("err", g)),
                          cache=cache)
        r.submit(Request(1, {"C_s": 1.0}, "steady"))
        await asyncio.sleep(0.01)
        _answer(pool.jobs[0][2])
        await asyncio.sleep(0.05)
        assert seen == [1]
        r.submit(Request(2, {"C_s": 1.0}, "steady"))  # the same run: from the cache
        await asyncio.sleep(0.05)
        assert seen == [1, 2] and len(pool.jobs) == 1

    asyncio.run(main())
