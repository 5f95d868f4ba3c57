"""The Lessons view: a guided sequence through the paper's figures, without a browser."""

import html

import pytest

pn = pytest.importorskip("panel")

import gearcore  # noqa: E402
from app.lessons_view import LessonsView, focus_window  # noqa: E402
from app.state import DashboardState  # noqa: E402
from gearcore.studies.lessons import default_lessons  # noqa: E402
from gearcore.model.figures import FIGURE_PRESETS  # noqa: E402

LESSONS = {lesson["id"]: lesson for lesson in default_lessons()}

ORDER = ["fig2", "fig3", "fig4", "fig5", "fig9", "fig10", "fig11", "fig12", "fig13", "fig14",
         "fig15", "fig16", "fig17"]


def make(**kw):
    """A state recording its requests (no solver) and a view on it, its focus calls in a list."""
    submitted = []
    state = DashboardState(submit=submitted.append)
    calls = []
    view = LessonsView(state, on_focus=calls.append, **kw)
    return state, view, calls, submitted


def esc(text):
    return html.escape(text, quote=False)


def test_lessons_view_starts_idle_and_asks_for_nothing():
    state, view, calls, submitted = make()
    assert view.names == ORDER
    assert not view.active and view.focus is None and view.window is None
    assert submitted == [] and calls == [] and state.preset == "default"
    assert view._prev.disabled and view._next.disabled and view._leave.disabled
    assert LESSONS["fig2"]["text"] not in view.text


def test_lessons_view_next_walks_all_steps_in_paper_order_and_stops_at_the_end():
    state, view, calls, submitted = make()
    view.start()
    seen = [view.lesson]
    while view.next():
        seen.append(view.lesson)
    assert seen == ORDER
    asked = [r.params == gearcore.preset(n).to_dict() for r, n in zip(submitted, ORDER)]
    assert asked == [True] * 13
    assert len(submitted) == 13  # one solve per step, none at the end
    assert state.preset == "fig17"
    assert "Lesson 13 of 13: Fig. 17" in view.text
    assert view._next.disabled and not view._prev.disabled
    assert view.next() is False
    assert view.lesson == "fig17" and len(submitted) == 13


def test_lessons_view_previous_walks_back_and_stops_at_the_first():
    state, view, calls, submitted = make()
    view.go("fig17")
    back = [view.lesson]
    while view.previous():
        back.append(view.lesson)
    assert back == ORDER[::-1]
    assert "Lesson 1 of 13: Fig. 2" in view.text
    assert view._prev.disabled and not view._next.disabled
    n = len(submitted)
    assert view.previous() is False
    assert view.lesson == "fig2" and len(submitted) == n


def test_lessons_view_step_applies_the_presets_params_and_scenario():
    state, view, calls, submitted = make()
    view.go("fig3")
    p = state.params
    for k, v in FIGURE_PRESETS["fig3"]["params"].items():
        assert getattr(p, k) == v
    assert state.scenario == "steady"
    view.next()  # fig4: fig3's speed and stiffness go back to the defaults
    p = state.params
    for k, v in FIGURE_PRESETS["fig4"]["params"].items():
        assert getattr(p, k) == v
    default = gearcore.GearboxParams()
    assert p.n_rated_rpm == default.n_rated_rpm and p.C == default.C
    view.go("fig10")
    assert state.params.C_s == FIGURE_PRESETS["fig10"]["params"]["C_s"] == 0.0
    assert state.scenario == "full" and submitted[-1].scenario == "full"
    view.go("fig13")
    assert state.params.faults == FIGURE_PRESETS["fig13"]["params"]["faults"]
    assert state.scenario == "steady"


def test_lessons_view_load_again_undoes_the_users_changes():
    state, view, calls, submitted = make()
    view.go("fig10")
    state.set_params(C_s=80.0)
    assert state.params.C_s == 80.0
    view._start.clicks += 1  # "Load again"
    assert state.params.C_s == 0.0 and view.lesson == "fig10"


def test_lessons_view_text_has_caption_lesson_and_the_focus_plot():
    state, view, calls, submitted = make()
    for name, symbol_unit in (("fig4", ("K_d", "[-]")), ("fig9", ("Δa", "[m/s²]")),
                              ("fig12", ("A_d", "[-]")), ("fig16", ("K_d1", "[-]"))):
        view.go(name)
        entry = LESSONS[name]
        text = view.text
        assert f"<b>{esc(entry['title'])}: {esc(entry['caption'])}</b>" in text
        assert esc(entry["text"]) in text
        look = text.split("Look at:</b>", 1)[1]
        assert look.lstrip().startswith(symbol_unit[0] + ",") and symbol_unit[1] in look
    view.go("fig9")
    assert "(d) Δa, period 4" in view.text  # the zoomed Δa panel, not the overview (b)


def test_lessons_view_text_pane_is_one_fixed_size_pane():
    state, view, calls, submitted = make(width=320, height=280)
    pane = view._text
    view.go("fig2")
    first = pane.object
    view.go("fig15")
    assert view._text is pane and pane.object != first
    assert (pane.width, pane.height) == (320, 280)
    assert "overflow-y: auto" in pane.stylesheets[0]


def test_lessons_view_points_at_each_steps_focus_and_leaving_gives_none():
    state, view, calls, submitted = make()
    view.start()
    while view.next():
        pass
    assert calls == [LESSONS[n]["focus"] for n in ORDER]
    assert view.focus == "Kd1"  # fig17
    view._leave.clicks += 1
    assert calls[-1] is None and view.focus is None and view.window is None
    assert not view.active and view._next.disabled
    n = len(calls)
    view.leave()  # already left: no second call
    assert len(calls) == n
    assert state.preset == "fig17"  # leaving keeps the parameters


def test_lessons_view_focus_param_can_be_watched():
    state, view, calls, submitted = make()
    seen = []
    view.param.watch(lambda e: seen.append((e.new, view.window, view.generation)), "focus")
    view.go("fig9")
    assert seen == [("Da", focus_window("fig9"), submitted[-1].generation)]


def test_lessons_view_window_of_the_focus_plot():
    state, view, calls, submitted = make()
    view.go("fig2")
    assert view.window == (50.0, 53.0, "T")
    view.go("fig9")  # the window is given in s: dashboard units are ms
    t0, t1, unit = view.window
    T = 60.0 / (980.0 * 20)
    assert unit == "ms" and t0 == pytest.approx(3000.0) and t1 == pytest.approx(3e3 + 3e3 * T)
    view.go("fig5")  # the sweep's panel has no window
    assert view.window is None
    view.go("fig13")
    assert view.window == (60.0, 80.0, "T")


def test_lessons_view_generation_names_the_steps_request():
    state, view, calls, submitted = make()
    gens = []
    view.param.watch(lambda e: gens.append(e.new), "generation")
    view.go("fig13")
    view.next()  # fig14: the same window as fig13, so only generation tells the loads apart
    assert view.window == focus_window("fig13")
    assert gens == [submitted[-2].generation, submitted[-1].generation]
    assert gens[1] == gens[0] + 1


def test_lessons_view_select_loads_the_chosen_step():
    state, view, calls, submitted = make()
    view._select.value = "fig11"
    assert view.active and view.lesson == "fig11" and state.preset == "fig11"
    assert state.params.a_e == FIGURE_PRESETS["fig11"]["params"]["a_e"]
    assert "Lesson 7 of 13: Fig. 11" in view.text and calls == ["Da"]
    view._next.clicks += 1
    assert view._select.value == "fig12" and state.params.r == 0.3


def test_lessons_view_follows_the_dashboards_preset_choice():
    state, view, calls, submitted = make()
    view.go("fig2")
    state.apply_preset("fig16")  # the dashboard's own preset select
    assert view.lesson == "fig16" and view.focus == "Kd1" and calls[-1] == "Kd1"
    assert len(submitted) == 2  # the dashboard's request only, no second solve
    assert view.generation == submitted[-1].generation
    state.apply_preset("default")
    assert not view.active and calls[-1] is None
    state.apply_preset("fig3")  # not in a lesson: nothing follows
    assert not view.active and view.lesson == "fig16"
