"""app/jobs.py: what the solver's workers run, and that a worker running it imports no panel.

A spawned worker unpickles each job by its module's name; a job living in a view
module would make it import panel and Bokeh (seconds and tens of MB per worker).
Here one worker runs a solve and each kind of tab job through the session runner,
then reports what it has imported.
"""

from __future__ import annotations

import asyncio
import math
import sys

import numpy as np
import pytest

import gearcore
from app.jobs import Failure, fig5_job, likeness_job, resonance_job, solve
from app.pool import SolverPool
from app.runner import SessionRunner
from app.state import Request
from gearcore.diagnostics.analysis import diagnose_views_job, runup_job

pytestmark = pytest.mark.slow

#: A short steady run (two mesh periods shown, none to settle).
QUICK = {"show_mesh": 2, "settle_mesh": 0}


def ui_modules():
    """The top-level packages of panel and Bokeh this process has imported (a job)."""
    return sorted({name.split(".")[0] for name in sys.modules} & {"panel", "bokeh"})


def test_solve_returns_the_result_itself_or_a_failure():
    r = solve(-1, 1, dict(QUICK), "steady", 10.0)
    assert isinstance(r, gearcore.Result) and r.meta["N"] > 0
    bad = solve(-1, 1, {"C_s": -5.0}, "steady", 10.0)
    assert isinstance(bad, Failure) and bad.kind == "input" and "C_s" in bad.message


def test_fig5_job_labels_each_error_mode_as_the_paper_writes_it():
    t = fig5_job(gearcore.GearboxParams(**QUICK).to_dict())
    modes = t.column("mode").to_pylist()
    a_e, e1 = t.column("a_e").to_pylist(), t.column("e1_um").to_pylist()
    assert sorted(set(modes)) == ["(0.1; e; 0)", "(0.5; -e; 0)", "(0.5; e; 0)"]
    for mode, a, e in zip(modes, a_e, e1):
        # the label's a_e and sign are the row's own (the sign bit: -0.0 is the -e mode)
        assert mode == f"({a:g}; {'-' if math.copysign(1.0, e) < 0 else ''}e; 0)"
    assert modes.count("(0.5; -e; 0)") == 11 and t.column("e_um").to_pylist() == [abs(e) for e in e1]


def test_a_worker_that_ran_every_kind_of_job_has_not_imported_panel_or_bokeh():
    pool = SolverPool(workers=1, start_method="spawn", cache_mb=0)
    try:
        pool.wait_ready(timeout=300)

        async def main():
            got = []
            runner = SessionRunner(pool, lambda g, sc, r: got.append(r), lambda g, t: got.append(t),
                                   loop=asyncio.get_running_loop(), busy_wait=60)
            runner.submit(Request(1, dict(QUICK), "steady"))
            while not got:
                await asyncio.sleep(0.05)
            assert isinstance(got[0], gearcore.Result)  # the Result itself, through the runner
            p = gearcore.GearboxParams(**QUICK).to_dict()
            answers = [await runner.run_job(fn, *args, lane=fn.__name__) for fn, args in (
                (diagnose_views_job, (p, 2, 20.0, 0, "pinion")), (runup_job, (p, 20.0, 0)),
                (resonance_job, (p,)), (fig5_job, (p,)), (likeness_job, (p,)))]
            assert all(a is not None for a in answers)
            seen = await runner.run_job(ui_modules)
            runner.close()
            return seen, len(set(pool.pids()))

        seen, workers = asyncio.run(main())
        assert workers == 1  # one worker ran them all
        assert seen == []
        # the check sees them where they are loaded: here, once a view module is imported
        # (not at the top: the worker imports this file to unpickle `ui_modules`)
        import app.sweep_view  # noqa: F401

        assert ui_modules() == ["bokeh", "panel"]
    finally:
        pool.shutdown()
