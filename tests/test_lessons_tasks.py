"""Lessons that ask: a task's predict-change-reveal round without a browser, its measured
numbers against an independent computation, the pinned second run, progress."""


import numpy as np
import pytest

pn = pytest.importorskip("panel")

import gearcore  # noqa: E402
from app.lessons_view import LessonsView  # noqa: E402
from app.state import DashboardState, Run  # noqa: E402
from gearcore.studies import lessons as L  # noqa: E402


class Lab:
    """A session state whose requests are solved at once (in this process), a lessons
    view on it, and the runs it pinned."""

    def __init__(self, lessons=None):
        self.state = DashboardState(submit=self._solve)
        self.pins = []
        self.view = LessonsView(self.state, on_pin=self._pin, lessons=lessons)

    def _solve(self, req):
        r = gearcore.simulate(gearcore.GearboxParams.from_dict(req.params), req.scenario)
        self.state.accept(Run(req.generation, req.scenario, r.signals, r.meta, r.params.to_dict()))

    def _pin(self, p, scenario):
        self.pins.append(p)
        if p is None:
            self.state.reference = None
            return
        r = gearcore.simulate(p, scenario)
        self.state.reference = Run(0, scenario, r.signals, r.meta, r.params.to_dict())


def spread(result, signal):
    """Tooth-to-tooth spread, computed here from the samples (not gearcore.studies.paper's code):
    every complete mesh period resampled on 128 points of tau, scatter about their mean over
    the mean's own variation."""
    tooth = np.asarray(result.tooth)
    starts = np.flatnonzero(np.diff(tooth) != 0) + 1
    grid = (np.arange(128) + 0.5) / 128
    y, tau = np.asarray(result[signal]), np.asarray(result.tau)
    rows = [np.interp(grid, tau[a:b], y[a:b]) for a, b in zip(starts[:-1], starts[1:])]
    X = np.array(rows)
    m = X.mean(axis=0)
    return np.sqrt(np.mean((X - m) ** 2)) / np.std(m)


def test_fig12_round_predict_apply_reveal_with_the_measured_spread():
    lab = Lab()
    v = lab.view
    v.go("fig12")
    assert v._task_box.visible and v._apply.disabled  # nothing predicted yet
    assert v.apply_change() is False
    v.predict("higher")
    assert not v._apply.disabled
    before_run = gearcore.simulate(gearcore.preset("fig12"), "steady")
    assert v.apply_change() is True
    assert lab.state.params.r == 1.0  # the button made the change
    assert v.reveal() is True
    out = v.revealed
    after_run = gearcore.simulate(gearcore.preset("fig12", r=1.0), "steady")
    assert out["before"] == pytest.approx(spread(before_run, "Ad"), rel=1e-9)
    assert out["after"] == pytest.approx(spread(after_run, "Ad"), rel=1e-9)
    assert out["after"] > out["before"] + 0.005
    assert out["outcome"] == "higher" and out["held"] is True
    assert "Your prediction held." in v._answer.object
    assert v.done == ["fig12"]
    assert "tasks done: 1 of 8" in v._progress.object


def test_fig13_pins_the_healthy_gear_and_counts_the_disturbed_periods():
    lab = Lab()
    v = lab.view
    v.go("fig13")
    # pinned by the lesson itself: the healthy gear, with the faulty run's constant A
    (p,) = lab.pins
    assert p.faults == [] and p.A == 80.0 and p.C_s == 0.0
    assert lab.state.reference is not None
    v.predict("1")  # "two to four"
    assert v.reveal() is True
    # independent count: periods (tooth changes) around the pass of tooth 5 at t = 65 T
    # whose largest |K_d - K_d(healthy)| exceeds a tenth of the healthy swing
    r = gearcore.simulate(gearcore.preset("fig13"), "steady")
    h = gearcore.simulate(gearcore.preset("fig13", faults=[]), "steady")
    d = np.abs(r.Kd - h.Kd)
    swing = h.Kd.max() - h.Kd.min()
    tooth = np.asarray(r.tooth)
    edges = np.concatenate([[0], np.flatnonzero(np.diff(tooth) != 0) + 1, [tooth.size]])
    dev = np.array([d[a:b].max() for a, b in zip(edges[:-1], edges[1:])]) / swing
    teeth = tooth[edges[:-1]]
    j = [k for k in np.flatnonzero(teeth == 5) if k >= 3 and k + 16 < dev.size][0]
    expected = int(np.sum(dev[j - 3:j + 17] > 0.1))
    assert v.revealed["after"] == expected == 3
    assert v.revealed["held"] is True
    # the next lesson without a pin unpins it
    v.go("fig12")
    assert lab.pins[-1] is None and lab.state.reference is None


def test_fig15_change_pins_the_healthy_run_again_with_the_change():
    lab = Lab()
    v = lab.view
    v.go("fig15")
    v.predict("lower")
    v.apply_change()
    assert lab.pins[-1].C_s == 50.0 and lab.pins[-1].faults == []
    v.reveal()
    out = v.revealed
    assert out["before"] > out["after"] and out["held"]


def test_a_change_by_the_student_opens_the_reveal_once_made():
    lab = Lab()
    v = lab.view
    v.go("fig3")
    v.predict("same")
    assert v._apply.label.startswith("My prediction is made")
    v.apply_change()
    assert lab.state.params.C == 1.4e9  # not made for them
    assert v._reveal.disabled and v.reveal() is False
    assert "Now make the change" in v._answer.object
    lab.state.set_params(C=2.0e9 * 1.01)  # a slider lands within 2 %
    assert not v._reveal.disabled
    v.reveal()
    out = v.revealed
    r0 = gearcore.simulate(gearcore.preset("fig3"), "steady")
    r1 = gearcore.simulate(gearcore.preset("fig3", C=2.02e9), "steady")
    assert out["before"] == pytest.approx(np.max(r0.Kd)) and out["after"] == pytest.approx(np.max(r1.Kd))
    assert out["outcome"] == "lower" and out["held"] is False
    assert "did not hold" in v._answer.object


def test_fig9_pearson_before_and_after_the_change_match_numpy():
    lab = Lab()
    v = lab.view
    v.go("fig9")
    v.predict("higher")
    v.apply_change()
    v.reveal()
    out = v.revealed
    for value, cs in ((out["before"], 50.0), (out["after"], 0.0)):
        r = gearcore.simulate(gearcore.preset("fig9", C_s=cs), "full")
        m = np.asarray(r.period) == 4
        assert value == pytest.approx(np.corrcoef(r.Kd[m], r.Da[m])[0, 1], rel=1e-9)
    assert out["held"] is True


def test_done_is_kept_by_its_text_and_unknown_ids_dropped():
    lab = Lab()
    v = lab.view
    assert v.set_done("fig13,nope,fig2") == ["nope"]
    assert v.done == ["fig2", "fig13"]
    assert "tasks done: 2 of 8" in v._progress.object


def test_teacher_notes_hidden_unless_asked():
    lab = Lab()
    v = lab.view
    v.go("fig2")
    notes = L.default_lessons().by_id("fig2")["notes"]
    assert notes and notes not in v.text
    v._teacher.value = True
    assert "Teacher's notes" in v.text and notes in v.text


def test_error_function_drawn_and_fig12_as_three_small_multiples():
    lab = Lab()
    v = lab.view
    v.go("fig12")
    assert v._drawing_box.visible
    figs = v._drawing.object.children
    assert [f.title.text for f in figs] == ["E_r, r = 0.1", "E_r, r = 0.3", "E_r, r = 1"]
    assert figs[0].y_range.start == figs[2].y_range.start  # one scale for the three
    v.go("fig17")
    fig = v._drawing.object
    # the pit: tooth 5's error 20 µm below its neighbours' in the middle of its period
    x, er = (np.asarray(fig.renderers[-1].data_source.data[k]) for k in ("x", "y"))
    mid = lambda k: er[np.argmin(np.abs(x - (60 + k + 0.5)))]  # noqa: E731
    assert gearcore.preset("fig17").r == 0.0  # all teeth alike: the difference is the pit
    assert mid(4) - mid(5) == pytest.approx(20.0, abs=0.5) and mid(4) > 0
    v.go("fig2")
    assert not v._drawing_box.visible


def test_a_teachers_lessons_replace_the_built_in_ones():
    text = """
title: My course
lessons:
  - id: warmup
    preset: default
    title: Warm-up
    text: The default drive.
    focus: Da
    params: {C_s: 10}
    notes: Start here.
"""
    lab = Lab()
    lab.view._on_file("course.yaml", text.encode())
    assert lab.view.names == ["warmup"] and lab.view._select.value == "warmup"
    lab.view._select.value = "fig2"  # a page still showing the old choice: not a lesson here
    assert lab.view.names == ["warmup"] and lab.view.lesson == "warmup"
    assert "course.yaml" in lab.view._file.object
    lab.view.start()
    assert lab.state.params.C_s == 10.0 and "Lesson 1 of 1: Warm-up" in lab.view.text
    lab.view._on_file("<b>bad</b>.yaml", b"lessons:\n  - id: x\n    preset: nope\n")
    shown = lab.view._file.object
    assert "&lt;b&gt;bad&lt;/b&gt;.yaml was refused" in shown and "<b>bad</b>" not in shown
    assert "line 3:" in shown and lab.view.names == ["warmup"]
