"""The walk of one slider change through a page (docs/architecture.md).

A C_s change enters each room once, in order: the controls, the session state, the
session's runner, the pool, the worker's job, gearcore, and back (as the run's
`gearcore.Result`) to the state, which the plots view watches.  The page is built
without a browser on a pool that runs its jobs in this process, so every call can be
traced (`sys.setprofile`).

A room is entered when code of another room calls into it; what a room calls of
gearcore's declaration or plotting helpers, of panel or of param belongs to that room.
A coroutine resuming is not an entry.  The state's other watchers, which only show
what the state holds (the controls' values in force, the busy line, the address, the
tabs, the lessons, the download buttons), are not on the walk.
"""

import asyncio
import concurrent.futures
import inspect
import sys

import pytest

pytest.importorskip("panel")

import gearcore  # noqa: E402
from app import jobs  # noqa: E402
from app.controls import LogSlider  # noqa: E402
from app.views import Dashboard  # noqa: E402
from test_app_state import FakePool  # noqa: E402


class InlinePool(FakePool):
    """The pool's door without processes: a job runs at once, here (traceable)."""

    def submit(self, slot, generation, params, scenario, max_seconds):
        fut = concurrent.futures.Future()
        fut.set_result(jobs.solve(-1, generation, params, scenario, max_seconds))
        return None, fut


#: Watchers of the state that only show what it holds: not on the walk.
OUTPUTS = ("Controls.sync", "Controls.__init__.<locals>", "StatusBar.", "Address.", "Tabs.",
           "Exports.", "LessonsView.", "CompareView.")


def room_of(frame):
    """The room of a frame's code, or None (panel, param, asyncio, ...: transparent)."""
    module = frame.f_globals.get("__name__", "")
    name = frame.f_code.co_qualname
    if any(name.startswith(o) for o in OUTPUTS):
        return "output"
    if module == "app.controls":
        return "controls"
    if module == "app.state" or module.startswith("app.state_"):
        return "state"  # DashboardState and its parts in files of their own
    if module == "app.plots_view":
        return "plots"
    if module == "app.views":
        return "views"  # the page's assembly: not a room a change should pass through
    if name.startswith("InlinePool.") or name.startswith("SolverPool."):
        return "pool"
    if name in ("solve", "run_job") and module.startswith("app."):
        return "job"
    if name.startswith(("SessionRunner.", "ResultCache.")):
        return "runner"
    if module.startswith("gearcore") and not module.startswith("gearcore.plotting"):
        return "gearcore"
    return None


names = []


def walk_of(change):
    """The rooms entered while `change()` runs (and the loop serves it), in order."""
    entries, seen, rooms = [], set(), {}
    names.clear()

    def caller_room(frame):
        """The room of the nearest caller that has one (frames kept in `rooms`)."""
        f = frame.f_back
        while f is not None:
            r = rooms.get(f)
            if r is not None:
                return r
            f = f.f_back
        return None

    def profile(frame, event, arg):
        if event != "call":
            return
        code = frame.f_code
        if code.co_flags & (inspect.CO_COROUTINE | inspect.CO_GENERATOR):
            if frame in seen:
                return  # a coroutine resuming
            seen.add(frame)
        r = room_of(frame)
        if r is None:
            return
        caller = caller_room(frame)
        if caller == "output":
            r = "output"  # what a watcher that only shows the state calls
        elif r == "gearcore" and caller not in ("job", "gearcore"):
            r = caller  # the declaration or a helper used by another room: that room's
        rooms[frame] = r
        if r is None or r == "output":
            return
        if r != caller and (not entries or entries[-1] != r):
            entries.append(r)
            names.append((r, code.co_qualname, frame.f_globals.get("__name__")))

    async def main():
        sys.setprofile(profile)
        try:
            await change()
        finally:
            sys.setprofile(None)

    asyncio.run(main())
    return entries


def test_a_C_s_change_enters_each_room_once_in_order():
    async def scenario(holder):
        dash = Dashboard(pool=InlinePool())
        for _ in range(400):  # the first solve of the page
            if dash.state.run is not None:
                break
            await asyncio.sleep(0.01)
        holder["dash"] = dash

    holder = {}
    asyncio.run(scenario(holder))
    dash = holder["dash"]
    assert dash.state.run is not None
    made = []
    result_init = gearcore.Result.__init__

    def remember(self, *args, **kw):
        result_init(self, *args, **kw)
        made.append(self)

    slider, runner, state = dash.widgets["C_s"], dash.runner, dash.state
    u = LogSlider.to_u(120.0)

    async def change():
        runner._loop = asyncio.get_running_loop()
        gearcore.Result.__init__ = remember
        try:
            slider.value = u  # as Panel sets it from the browser
            for _ in range(400):
                if state.run._params_dict["C_s"] == 120.0:
                    break
                await asyncio.sleep(0.01)
        finally:
            gearcore.Result.__init__ = result_init

    walk = walk_of(change)
    assert dash.state.run.params["C_s"] == 120.0
    assert walk == ["controls", "state", "runner", "pool", "job", "gearcore", "state", "plots"], names
    # the run drawn is the Result gearcore made: the same arrays, nothing copied on the way
    assert len(made) == 1
    assert dash.state.run.Kd is made[0].Kd and isinstance(dash.state.run, gearcore.Result)
    assert dash.plots_view.drawn is not None
