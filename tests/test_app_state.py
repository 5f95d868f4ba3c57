"""The dashboard's session state and request coalescing, without a browser."""

import asyncio
import json
import os
import signal

import numpy as np
import pytest

import gearcore
from app.jobs import Failure, solve
from app.pool import SolverPool
from app.runner import BUSY_MESSAGE, CRASH_MESSAGE, SessionRunner
from app.state import (DashboardState, MAX_SAMPLES, Request, Run, expected_samples,
                       regime)
from app.views import LogSlider, param_widget
from gearcore.model.result import SIGNALS
from gearcore import GearboxParams


def fake_run(req, **meta):
    """A Run answering `req` without solving."""
    t = np.linspace(0.15, 0.33, 64)
    sig = {k: np.zeros_like(t) for k in gearcore.SIGNALS}
    sig["t"] = t
    m = {"N": 0.14, "f_mesh": 326.7, "f_n": 2333.5, "T": 3.06e-3, "T_n": 4.3e-4,
         "n_op_rpm": 980.0, "solver": {"wall_time_s": 0.02}}
    m.update(meta)
    return Run(req.generation, req.scenario, sig, m, req.params)


# -- one change, one solve ---------------------------------------------------
def test_state_setting_parameters_triggers_one_solve():
    s = DashboardState()
    assert s.requests == []
    assert s.set_params(C_s=0.0, l_um=50.0)
    assert len(s.requests) == 1
    req = s.requests[0]
    assert req.params["C_s"] == 0.0 and req.params["l_um"] == 50.0
    assert req.scenario == "steady" and req.generation == 1
    assert s.busy


def test_state_unchanged_value_triggers_no_solve():
    s = DashboardState()
    s.set_params(C_s=50.0)  # the default
    assert s.requests == []


def test_state_scenario_change_triggers_one_solve():
    s = DashboardState()
    s.scenario = "full"
    assert [r.scenario for r in s.requests] == ["full"]


def test_state_preset_is_one_solve_with_its_scenario():
    s = DashboardState()
    s.apply_preset("chaari2012")
    assert len(s.requests) == 1
    assert s.requests[0].params["z1"] == 20 and s.requests[0].params["C"] == 2.1e8
    assert s.requests[0].scenario == gearcore.PRESETS["chaari2012"]["scenario"]


def test_state_preset_menu_lists_every_preset(monkeypatch):
    monkeypatch.setitem(gearcore.PRESETS, "fig99", {"doc": "x", "scenario": "full",
                                                    "params": {"C_s": 0.0}})
    s = DashboardState()
    assert "fig99" in s.param.preset.objects
    s.apply_preset("fig99")
    assert s.requests[-1].scenario == "full" and s.requests[-1].params["C_s"] == 0.0


def test_state_rejected_value_gives_message_and_changes_nothing():
    s = DashboardState()
    before = dict(s.values)
    assert not s.set_params(C_s=-1.0)
    assert "C_s" in s.message and s.message_kind == "warning"
    assert s.values == before and s.requests == []
    # a cross-condition (a_k <= b_k)
    assert not s.set_params(a_k=0.5)
    assert "a_k" in s.message and s.values == before
    # the next good change clears the warning
    assert s.set_params(C_s=1.0)
    assert s.message == ""


# -- stale results -----------------------------------------------------------
def test_state_stale_results_are_dropped():
    s = DashboardState()
    s.set_params(C_s=10.0)
    s.set_params(C_s=20.0)
    r1, r2 = s.requests
    assert s.accept(fake_run(r2))
    assert s.run.generation == r2.generation
    assert not s.accept(fake_run(r1))  # older than the one shown
    assert s.run.generation == r2.generation
    assert not s.busy


def test_state_result_of_another_scenario_is_dropped():
    s = DashboardState()
    s.set_params(C_s=10.0)
    old = s.requests[-1]
    s.scenario = "full"
    assert not s.accept(fake_run(old))
    assert s.run is None and s.busy


def test_state_superseded_full_run_is_dropped():
    s = DashboardState()
    s.scenario = "full"
    s.set_params(C_s=10.0)
    first, newest = s.requests
    assert not s.accept(fake_run(first))
    assert s.accept(fake_run(newest))


def test_state_steady_run_newer_than_shown_is_drawn_while_dragging():
    s = DashboardState()
    for v in (10.0, 11.0, 12.0):
        s.set_params(C_s=v)
    r1, r2, r3 = s.requests
    assert s.accept(fake_run(r1))  # follows the drag with one solve of lag
    assert s.busy  # the newest is still coming
    assert s.accept(fake_run(r3))
    assert not s.accept(fake_run(r2))
    assert not s.busy


def test_state_failure_keeps_settings_and_last_run():
    s = DashboardState()
    s.set_params(C_s=10.0)
    s.accept(fake_run(s.requests[-1]))
    shown = s.run
    s.set_params(C_s=20.0)
    s.fail(s.requests[-1].generation, "The solver process stopped unexpectedly.")
    assert s.run is shown and s.values["C_s"] == 20.0
    assert "stopped unexpectedly" in s.message and s.message_kind == "danger"
    assert not s.busy
    s.set_params(C_s=30.0)
    assert s.accept(fake_run(s.requests[-1]))
    assert s.message == ""


def test_state_failure_of_superseded_request_is_quiet():
    s = DashboardState()
    s.set_params(C_s=10.0)
    s.set_params(C_s=20.0)
    s.fail(s.requests[0].generation, "cancelled")
    assert s.message == "" and s.busy


def test_state_refuses_runs_too_large_to_draw():
    s = DashboardState()
    seen = []
    s.param.watch(lambda e: seen.append(e.new), "values")
    assert not s.set_params(show_mesh=5000, samples_per_mesh=2048)
    # 5000 x 2048 samples is over the limit: refused, and the values in force are kept and
    # announced again (so every control and the address show them)
    assert 5000 * 2048 > MAX_SAMPLES
    assert s.requests == [] and "samples" in s.message and "kept" in s.message
    assert s.values["show_mesh"] == 60 and s.values["samples_per_mesh"] == 128
    assert expected_samples(s.params, "steady") == 60 * 128
    assert seen and seen[-1]["show_mesh"] == 60
    assert "show_mesh" not in s.query()
    # the full run over the limit: the scenario stays steady
    assert s.set_params(t_const=10.0, t_ramp=10.0, t_free=10.0, samples_per_mesh=512)
    n = len(s.requests)
    s.scenario = "full"
    assert s.scenario == "steady" and len(s.requests) == n and "full run" in s.message


def test_state_refused_value_announces_the_values_in_force():
    s = DashboardState()
    seen = []
    s.param.watch(lambda e: seen.append(dict(e.new)), "values")
    assert not s.set_params(C=1e12)
    assert "C" in s.message and seen and seen[-1]["C"] == s.params.C
    assert not s.set_params(seed=-3)
    assert "seed" in s.message and seen[-1]["seed"] == s.params.seed


def test_state_link_holds_the_view_and_the_reference():
    s = DashboardState()
    s.set_params(C_s=0.0)
    s.accept(fake_run(s.requests[-1]))
    s.pin()
    s.set_params(C_s=20.0)
    s.set_view(win="50,53", tab="compare", cmp="Kd,Da")
    q = s.query()
    t = DashboardState()
    t.apply_query(q)
    assert t.params.C_s == 20.0 and t.view == {"win": "50,53", "tab": "compare", "cmp": "Kd,Da"}
    ref_p, ref_scenario = t.link_reference
    assert ref_p.C_s == 0.0 and ref_scenario == "steady"
    # a bad reference is reported and not pinned
    u = DashboardState()
    u.apply_query("ref.C_s=-5")
    assert u.link_reference is None and "ref.C_s" in u.message


# -- comparing and status ----------------------------------------------------
def test_state_pin_and_clear():
    s = DashboardState()
    assert not s.pin()
    s.set_params(C_s=10.0)
    s.accept(fake_run(s.requests[-1]))
    assert s.pin() and s.reference is s.run
    s.clear_pin()
    assert s.reference is None


@pytest.mark.parametrize("N, expected", [(0.14, "under"), (0.79, "under"), (0.8, "at"),
                                         (1.0, "at"), (1.2, "at"), (1.21, "over")])
def test_regime_bands(N, expected):
    assert regime(N) == expected


def test_state_status_line():
    s = DashboardState()
    s.set_params(C_s=10.0)
    s.accept(fake_run(s.requests[-1], N=1.05))
    text = s.status()
    assert "326.7 Hz" in text and "2334 Hz" in text and "at resonance" in text
    assert "solved in 20 ms" in text


# -- files and links ---------------------------------------------------------
def test_state_load_json_roundtrip():
    s = DashboardState()
    s.set_params(C_s=0.0, faults=[{"kind": "broken", "tooth": 3}])
    text = s.params_json()
    other = DashboardState()
    assert other.load_json(text.encode())
    assert other.values == s.values
    assert gearcore.GearboxParams.from_json(text) == s.params  # what gearcore simulate --params reads


@pytest.mark.parametrize("data, words", [
    (b"{not json", "not valid JSON"),
    (b"[1, 2]", "not a JSON object"),
    (b"\xff\xfe\x00", "not a text file"),
    (json.dumps({"C_s": 1e9}).encode(), "C_s"),
    (json.dumps({"bogus": 1}).encode(), "bogus"),
    (b"{" + b" " * 1_100_000 + b"}", "at most"),
])
def test_state_bad_parameter_file_changes_nothing(data, words):
    s = DashboardState()
    before = dict(s.values)
    assert not s.load_json(data, "p.json")
    assert words in s.message and s.values == before and s.requests == []


def test_state_query_roundtrip():
    s = DashboardState()
    s.set_params(C_s=0.0, e1_um=-5.5, seed=7, faults=[{"kind": "pitting", "tooth": 2, "depth_um": 20.0,
                                                       "start": 0.3, "end": 0.6}], A=12.0)
    s.scenario = "full"
    s.x_unit = "T"
    q = s.query()
    other = DashboardState()
    assert other.apply_query(q) == []
    assert other.values == s.values and other.scenario == "full" and other.x_unit == "T"
    assert len(other.requests) == 1


def test_state_bad_query_value_keeps_default_and_says_so():
    s = DashboardState()
    problems = s.apply_query("C_s=999999&l_um=20&z1=abc&nope=1")
    assert len(problems) == 3
    assert "C_s" in s.message and "out of range" in s.message
    assert s.values["C_s"] == 50.0 and s.values["l_um"] == 20.0 and s.values["z1"] == 20
    assert len(s.requests) == 1


def test_state_reset_returns_to_the_preset():
    s = DashboardState()
    s.set_params(C_s=0.0)
    s.reset()
    assert s.values == gearcore.GearboxParams().to_dict()


# -- the runner: coalescing, cancelling, recovering ----------------------------
class FakePool:
    """Answers solves when told to (no processes)."""

    def __init__(self):
        self.cancel = [0] * 4
        self.progress = [0.0] * 4
        self.jobs = []

    def acquire_slot(self):
        return 0

    def release_slot(self, slot):
        pass

    def submit(self, slot, generation, params, scenario, max_seconds):
        import concurrent.futures

        fut = concurrent.futures.Future()
        self.jobs.append((generation, scenario, fut))
        return None, fut

    def rebuild(self, ex):
        pass

    def kill_workers(self, ex=None):
        pass


def _answer(fut, status="ok"):
    empty = gearcore.Result({name: np.empty(0) for name in SIGNALS}, {}, {})
    fut.set_result(empty if status == "ok" else Failure(status))


def test_runner_coalesces_to_one_in_flight_and_the_newest_pending():
    async def main():
        pool = FakePool()
        got = []
        r = SessionRunner(pool, lambda g, sc, out: got.append(g), lambda g, t: got.append(("err", g)))
        for g in range(1, 6):
            r.submit(Request(g, {}, "steady"))
        await asyncio.sleep(0.01)
        assert [j[0] for j in pool.jobs] == [1]  # one in flight
        assert r.pending.generation == 5  # one pending, the newest
        _answer(pool.jobs[0][2])
        await asyncio.sleep(0.05)
        assert [j[0] for j in pool.jobs] == [1, 5]
        _answer(pool.jobs[1][2])
        await asyncio.sleep(0.05)
        assert got == [1, 5] and r.inflight is None and r.started == [1, 5]

    asyncio.run(main())


def test_runner_cancels_a_superseded_full_run():
    async def main():
        pool = FakePool()
        errors = []
        r = SessionRunner(pool, lambda *a: None, lambda g, t: errors.append((g, t)))
        r.submit(Request(1, {}, "full"))
        await asyncio.sleep(0.01)
        r.submit(Request(2, {}, "full"))
        assert pool.cancel[0] == 1  # the worker's progress callback now returns False
        _answer(pool.jobs[0][2], "cancelled")
        await asyncio.sleep(0.05)
        assert errors == [(1, "")]  # quiet
        assert [j[0] for j in pool.jobs] == [1, 2]

    asyncio.run(main())


def test_worker_solve_reports_errors_as_data():
    out = solve(-1, 1, {"C_s": 0.0, "show_mesh": 2, "settle_mesh": 0}, "steady", 10.0)
    assert isinstance(out, gearcore.Result) and out.meta["N"] > 0
    out = solve(-1, 1, {"C_s": -5.0}, "steady", 10.0)
    assert out.status == "error" and out.kind == "input" and "C_s" in out.message


def test_runner_refuses_when_the_server_is_busy():
    async def main():
        pool = FakePool()
        pool.busy = lambda: True
        errors = []
        r = SessionRunner(pool, lambda *a: None, lambda g, t: errors.append((g, t)),
                          busy_wait=0.2)
        r.submit(Request(1, {}, "steady"))
        await asyncio.sleep(0.05)
        assert errors == [] and pool.jobs == []  # still waiting for room
        await asyncio.sleep(0.4)
        assert errors == [(1, BUSY_MESSAGE)] and pool.jobs == []

    asyncio.run(main())


def _runner_on_a_queue_full_for(seconds):
    """A runner on a FakePool whose queue is full for `seconds` (call inside the loop)."""
    pool = FakePool()
    free_at = asyncio.get_running_loop().time() + seconds
    pool.busy = lambda: asyncio.get_running_loop().time() < free_at
    errors = []
    r = SessionRunner(pool, lambda *a: None, lambda g, t: errors.append((g, t)), busy_wait=5)
    return pool, r, errors


def test_runner_waits_for_room_in_a_full_queue_then_solves():

    async def main():
        pool, r, errors = _runner_on_a_queue_full_for(0.3)
        r.submit(Request(1, {}, "steady"))
        await asyncio.sleep(0.1)
        assert pool.jobs == []  # the queue is full: nothing submitted yet
        await asyncio.sleep(0.5)
        assert len(pool.jobs) == 1 and errors == []  # room came: solved, no message

    asyncio.run(main())


def test_a_newer_request_replaces_one_waiting_for_room():

    async def main():
        pool, r, errors = _runner_on_a_queue_full_for(0.3)
        r.submit(Request(1, {}, "steady"))
        r.submit(Request(2, {"C_s": 10.0}, "steady"))
        await asyncio.sleep(0.7)
        assert errors == [(1, "")]  # the older one gave way silently
        assert [j[0] for j in pool.jobs] == [2]  # only the newest was solved

    asyncio.run(main())


@pytest.mark.slow
def test_pool_replaces_a_killed_worker_and_the_next_solve_works():
    pool = SolverPool(workers=2)
    try:
        pool.wait_ready(timeout=120)
        assert len(pool.pids()) == 2

        async def main():
            loop = asyncio.get_running_loop()
            results, errors = [], []
            done = asyncio.Event()

            def on_result(g, sc, out):
                results.append(g)
                done.set()

            def on_error(g, t):
                errors.append((g, t))
                done.set()

            r = SessionRunner(pool, on_result, on_error, loop=loop)
            long_run = {"t_runup": 10.0, "t_free": 10.0, "t_ramp": 10.0, "t_const": 10.0}
            r.submit(Request(1, long_run, "full"))
            await asyncio.sleep(0.5)
            for pid in pool.pids():
                os.kill(pid, signal.SIGKILL)
            await asyncio.wait_for(done.wait(), 60)
            assert errors == [(1, CRASH_MESSAGE)] and pool.restarts == 1
            done.clear()
            r.submit(Request(2, {"show_mesh": 4}, "steady"))
            await asyncio.wait_for(done.wait(), 60)
            assert results == [2]

        asyncio.run(main())
    finally:
        pool.shutdown()


def test_C_s_slider_is_log_like_over_the_declared_range_and_holds_the_round_values():
    lo, hi = GearboxParams.param["C_s"].bounds
    w = param_widget("C_s", 50.0)
    assert w.start == 0.0 and w.end == pytest.approx(np.log10(1 + hi))  # from the declaration
    for v in (0.0, 5.0, 50.0, 500.0, hi):
        assert LogSlider.to_value(LogSlider.to_u(v), lo, hi) == v
    # each round value owns a stretch of the track, not a single position: 5 and 50 are
    # reached from anywhere within +-0.03 of their positions (about 2 px of a 330 px track
    # per 0.01 over 3.3 decades)
    for v in (5.0, 50.0, 500.0):
        u = LogSlider.to_u(v)
        assert LogSlider.to_value(u - 0.03, lo, hi) == v == LogSlider.to_value(u + 0.03, lo, hi)
    # decades are equally far apart above the knee: 5 -> 50 -> 500 about one unit of u each
    d1 = LogSlider.to_u(50.0) - LogSlider.to_u(5.0)
    d2 = LogSlider.to_u(500.0) - LogSlider.to_u(50.0)
    assert 0.9 < d1 < 1.0 and 0.99 < d2 < 1.0


def test_a_links_zoom_window_at_the_records_start_is_kept():
    """The address writes a window with six significant digits: one that starts at the
    record's first sample reads back a hair before it, and must still be the window shown
    (not the whole record), and be written back as it came."""
    from app.views import Dashboard

    asyncio.set_event_loop(asyncio.new_event_loop())  # the runner's (asyncio.run closed the last)
    dash = Dashboard(pool=FakePool(), query={"win": "153.061,162.245"})
    req = dash.state.requests[-1] if dash.state.requests else None
    gen = dash.state.generation
    t = np.linspace(0.15306122448979593, 0.3367107780612245, 640)  # [s]: 153.0612... ms on
    run = fake_run(req or Request(gen, dash.state.values, "steady"))
    run = Run(gen, "steady", {**run.signals, **{k: np.zeros_like(t) for k in run.signals}, "t": t},
              run.meta, run.params)
    assert dash.state.accept(run)
    assert dash._drawn["window"][0] == pytest.approx(153.06122448979593, abs=1e-9)
    assert dash._drawn["window"][1] == pytest.approx(162.245, abs=1e-9)
    assert (dash.plots.x_range.start, dash.plots.x_range.end) == dash._drawn["window"]
    assert dash._view_now()["win"] == "153.061,162.245"
