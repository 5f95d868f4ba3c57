"""A full run's answer crosses from the worker through a file, and arrives bit for bit.

`app.jobs.Spilled` pickles a large `gearcore.Result`'s arrays into a file of the pool's
folder; unpickled it is the Result again and the file is gone.  The truth is the
Result as the solver made it (the same call in this process: a solve is reproducible).
"""

import asyncio
import os
import pickle

import numpy as np
import pytest

import gearcore
from app import jobs
from app.jobs import SPILL_BYTES, Spilled
from app.pool import SolverPool
from app.runner import SessionRunner
from app.state import Request

#: a short full run: every period, some 40 000 samples (over SPILL_BYTES)
SHORT_FULL = {"t_runup": 0.25, "t_free": 0.1, "t_ramp": 0.1, "t_const": 0.1}


def _same_result(a, b):
    assert list(a.signals) == list(b.signals)
    for k in a.signals:
        x, y = np.asarray(a.signals[k]), np.asarray(b.signals[k])
        assert x.dtype == y.dtype and x.shape == y.shape, k
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), k
    assert a.params.to_dict() == b.params.to_dict()

    def plain(meta):  # the solve's wall time is the one thing of a run not reproduced
        return {**meta, "solver": {k: v for k, v in meta["solver"].items() if k != "wall_time_s"}}

    assert plain(a.meta) == plain(b.meta)


@pytest.fixture(scope="module")
def full():
    return gearcore.simulate(SHORT_FULL, "full", max_seconds=None)


def test_spilled_result_round_trips_and_leaves_no_file(full, tmp_path):
    size = sum(np.asarray(v).nbytes for v in full.signals.values())
    assert size > SPILL_BYTES
    data = pickle.dumps(Spilled(full, str(tmp_path)))
    assert len(data) < size / 100  # the arrays are not in the pickle
    assert len(os.listdir(tmp_path)) == 1
    back = pickle.loads(data)
    assert type(back) is type(full)
    _same_result(back, full)
    assert os.listdir(tmp_path) == []


def test_without_its_folder_the_result_travels_in_the_pickle(full, tmp_path):
    back = pickle.loads(pickle.dumps(Spilled(full, str(tmp_path / "gone"))))
    _same_result(back, full)


def test_a_steady_run_is_not_spilled(tmp_path, monkeypatch):
    monkeypatch.setattr(jobs, "_SPILL_DIR", str(tmp_path))
    r = jobs._answer(gearcore.simulate({}, "steady"))
    assert isinstance(r, gearcore.Result)


def test_a_full_run_through_the_pool_is_the_solvers_and_its_file_is_removed(full):
    pool = SolverPool(workers=1, start_method="spawn", cache_mb=0)
    try:
        pool.wait_ready(timeout=300)

        async def main():
            got = []
            runner = SessionRunner(pool, lambda g, sc, r: got.append(r), lambda g, t: got.append(t),
                                   loop=asyncio.get_running_loop(), busy_wait=60)
            runner.submit(Request(1, dict(SHORT_FULL), "full"))
            while not got:
                await asyncio.sleep(0.05)
            runner.close()
            return got[0]

        answer = asyncio.run(main())
        assert isinstance(answer, gearcore.Result), answer
        _same_result(answer, full)
        assert os.path.isdir(pool.spill_dir) and os.listdir(pool.spill_dir) == []
    finally:
        pool.shutdown()
    assert not os.path.exists(pool.spill_dir)
