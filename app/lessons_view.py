"""Lessons in the dashboard: guided steps that ask, from a lessons data file (docs/lessons.md).

`LessonsView` walks through a `gearcore.lessons.Lessons` (by default the
package's own, one per figure of the paper, gearcore/data/lessons.yaml; a
teacher's file given by the environment variable ``GEARCORE_LESSONS`` or
uploaded on the page).  Loading a step

- calls ``state.apply_preset(preset)`` (and the lesson's own parameter changes)
  on the dashboard's `DashboardState`, so the parameters, the scenario and
  (after the solve) the plots follow;
- shows the step (``Lesson 3 of 13: Fig. 4``), its caption in bold, the lesson
  text, a line ``Look at: ...`` naming the plot that matters (the lesson's
  ``focus``), its links, and the teacher's notes when asked for;
- points at that plot: ``on_focus(signal)`` is called and the `focus`
  parameter is set; leaving the lessons calls ``on_focus(None)``;
- pins the lesson's second run (``pin``, the paper's grey curve) by itself:
  ``on_pin(params, scenario)`` once the lesson's run is shown (with that run's
  constant A), ``on_pin(None, None)`` to unpin a run an earlier lesson pinned;
- draws the error function of the lesson's gear (``draw``), as small
  multiples when the lesson varies a parameter (Fig. 12's three r).

A lesson with a task asks a question; the student predicts, the change is made
(by a button, or by the student), and the reveal reads the measured quantity
from the run shown (`gearcore.lessons.measure`) and says whether the
prediction held.  The lessons whose task was revealed are `done`; the page
keeps them in its address (``done=fig9,fig13``) beside the step (``lesson=``).

Parameters the dashboard can watch
----------------------------------
``focus``, ``window``, ``generation``, ``active``
    As before: the focus signal (or None), the zoom ``(t0, t1, x_unit)`` of the
    focus plot (x_unit ``"T"`` or ``"ms"``) or None, ``state.generation`` right
    after the step was loaded, and whether a lesson is loaded.
``done``
    The ids of the lessons whose task was revealed, in the lessons' order.
"""

from __future__ import annotations

import html
import logging
import math
import os

import numpy as np
import panel as pn
import param

import gearcore
from gearcore import lessons as L
from gearcore.paper import FIGURE_PRESETS
from gearcore.plotting import PANELS

from .text import plain_html
from .uploads import ChunkedUpload

__all__ = ["LessonsView", "lesson_text", "focus_window", "plot_name", "configured_lessons",
           "LESSONS_ENV"]

log = logging.getLogger("gearcore.app")

#: The environment variable naming a teacher's lessons file the dashboard loads.
LESSONS_ENV = "GEARCORE_LESSONS"

_PLOTS = {name: (sym, unit, meaning) for name, sym, unit, meaning in PANELS}
_CSS = """
:host { overflow-y: auto; border: 1px solid #d8dde6; border-radius: 4px; }
.gc-lesson { font-size: 13px; line-height: 1.35; padding: 6px 8px; }
.gc-lesson p { margin: 0 0 6px 0; }
.gc-lesson-step { color: #1f4e9c; font-weight: 600; margin-bottom: 4px; }
.gc-lesson-look { border-left: 3px solid #e67e22; padding-left: 6px; }
.gc-lesson-note { color: #555; font-size: 12px; }
.gc-lesson-teacher { background: #fff7e0; border-left: 3px solid #c9a227; padding: 3px 6px; }
"""
_SMALL_CSS = """
.gc-small { font-size: 12.5px; line-height: 1.35; }
.gc-small p { margin: 0 0 4px 0; }
.gc-held { color: #1e7b34; font-weight: 600; }
.gc-missed { color: #b03a2e; font-weight: 600; }
.gc-dots span { display: inline-block; width: 11px; height: 11px; margin: 0 2px 0 0;
  border-radius: 50%; border: 1px solid #1f4e9c; vertical-align: middle; }
.gc-dots span.d { background: #1f4e9c; }
.gc-dots span.c { outline: 2px solid #e67e22; outline-offset: 1px; }
.gc-dots span.t { border-style: solid; }
.gc-dots span.n { border-color: #aab4c4; }
.gc-err { color: #b03a2e; }
"""


def esc(text):
    return html.escape(str(text), quote=False)


def plot_name(signal):
    """'K_d, dynamic factor F/F_nom [-]': the dashboard's name of a plot, with its unit."""
    sym, unit, meaning = _PLOTS[signal]
    return f"{sym}, {meaning} [{unit}]"


def configured_lessons():
    """The lessons the dashboard starts with: the file named by GEARCORE_LESSONS, else the
    package's own.  Returns (Lessons, problem text or ''): a file that cannot be used is
    named with its mistakes, and the package's lessons are shown instead."""
    path = os.environ.get(LESSONS_ENV, "").strip()
    if not path:
        return L.default_lessons(), ""
    try:
        return _load_cached(path, os.stat(path).st_mtime_ns), ""
    except L.LessonsFileError as exc:
        log.warning("%s=%s refused: %s", LESSONS_ENV, path, exc)
        lines = "; ".join(str(p) for p in exc.problems[:5])
        return L.default_lessons(), (f"The lessons file {os.path.basename(path)} ({LESSONS_ENV}) "
                                     f"was refused: {lines}. The built-in lessons are shown.")
    except OSError as exc:
        log.warning("%s=%s cannot be read: %s", LESSONS_ENV, path, exc)
        return L.default_lessons(), (f"The lessons file {os.path.basename(path)} ({LESSONS_ENV}) "
                                     f"cannot be read ({exc.strerror or exc}). The built-in "
                                     "lessons are shown.")


_CACHE = {}


def _load_cached(path, mtime):
    key = (path, mtime)
    if key not in _CACHE:
        _CACHE.clear()
        _CACHE[key] = L.load_file(path)
    return _CACHE[key]


def focus_window(lesson):
    """The zoom of a lesson's focus plot: ``(t0, t1, x_unit)`` or None.

    The lesson's own ``window`` if given, else (a figure preset) the first panel of
    the figure that shows the focus signal with a window; a window in seconds is
    converted to ms.  `lesson` is a lesson dict or a figure preset's name.
    """
    if isinstance(lesson, str):
        lesson = L.default_lessons().by_id(lesson)
    if lesson.get("window"):
        return tuple(lesson["window"])
    entry = FIGURE_PRESETS.get(lesson["preset"])
    if entry is None:
        return None
    for panel in entry["panels"]:
        if panel["signal"] != lesson["focus"] or panel.get("window") is None:
            continue
        t0, t1 = (float(v) for v in panel["window"])
        unit = panel.get("window_unit")
        if unit == "T":
            return (t0, t1, "T")
        if unit == "s":
            return (t0 * 1e3, t1 * 1e3, "ms")
        raise ValueError(f"Preset '{lesson['preset']}': panel window_unit = {unit!r}; "
                         "allowed: 'T' or 's'.")
    return None


def _focus_panel(lesson):
    entry = FIGURE_PRESETS.get(lesson["preset"])
    if entry is None:
        return None
    mine = [p for p in entry["panels"] if p["signal"] == lesson["focus"]]
    zoomed = [p for p in mine if p.get("window") is not None]
    return (zoomed or mine or [None])[0]


def _where(lesson, window):
    """' (the figure's panel “(d) Δa, period 4”: t = 3000 to 3009.18 ms)' or ''."""
    panel = _focus_panel(lesson)
    if window is not None:
        t0, t1, unit = window
        span = f"t/T = {t0:.6g} to {t1:.6g}" if unit == "T" else f"t = {t0:.6g} to {t1:.6g} ms"
    elif panel is not None:
        span = f"operating period {panel['period']}" if panel.get("period") else "the whole run"
    else:
        return ""
    if panel is None:
        return f" ({span})"
    return f" (the figure's panel “{panel['label']}”: {span})"


def _notes(lesson):
    entry = FIGURE_PRESETS.get(lesson["preset"], {})
    notes = []
    if entry.get("variants") and not (lesson.get("draw") or {}).get("vary"):
        labels = ", ".join(v["label"] for v in entry["variants"])
        notes.append(f"The paper's figure shows {labels}; this step loads the preset's own "
                     "values: change the parameter to see the others.")
    if lesson.get("pin"):
        notes.append(f"In orange behind this run (the paper draws it in grey): the "
                     f"{lesson['pin']['label']}, pinned by the lesson (the same constant A, so "
                     "that A_d and K_d1 compare).")
    return notes


def _option(lesson, length=60):
    text = f"{lesson['title']}: {lesson['caption']}" if lesson["caption"] else lesson["title"]
    return text if len(text) <= length else text[:length - 1].rstrip() + "…"


def lesson_text(lesson, index, count, teacher=False):
    """The HTML the lessons pane shows for a lesson (step `index` counted from 0)."""
    parts = [f"<div class='gc-lesson-step'>Lesson {index + 1} of {count}: "
             f"{esc(lesson['title'])}</div>"]
    if lesson["caption"]:
        parts.append(f"<p><b>{esc(lesson['title'])}: {esc(lesson['caption'])}</b></p>")
    parts += [f"<p>{esc(lesson['text'])}</p>",
              f"<p class='gc-lesson-look'><b>Look at:</b> {esc(plot_name(lesson['focus']))}"
              f"{esc(_where(lesson, focus_window(lesson)))}</p>"]
    parts += [f"<p class='gc-lesson-note'>{esc(n)}</p>" for n in _notes(lesson)]
    if lesson["links"]:
        links = " · ".join(f"<a href='{plain_html(k['url'])}' target='_blank' "
                           f"rel='noopener noreferrer'>{esc(k['label'])}</a>"
                           for k in lesson["links"])
        parts.append(f"<p class='gc-lesson-note'>Read more: {links}</p>")
    if teacher and lesson["notes"]:
        parts.append(f"<p class='gc-lesson-teacher'><b>Teacher's notes:</b> "
                     f"{esc(lesson['notes'])}</p>")
    return "<div class='gc-lesson'>" + "".join(parts) + "</div>"


def _intro_text(lessons, index):
    lesson = lessons[index]
    title = esc(lessons.title) if lessons.title else f"{len(lessons)} lessons"
    return ("<div class='gc-lesson'>"
            f"<div class='gc-lesson-step'>{title}</div>"
            f"<p>{len(lessons)} lessons. Each loads a set of parameters, says what the plots "
            "show and which plot to look at; some ask you to predict what a change will do, "
            "then measure it from the run.</p>"
            f"<p>Chosen: lesson {index + 1}, {esc(lesson['title'])}. "
            "Press <b>Start</b> to load it, or choose another.</p></div>")


def _fmt(spec, v):
    if v is None or not math.isfinite(v):
        return "not defined"
    if spec["kind"] == "disturbed_periods":
        return f"{v:.0f}"
    return f"{v:.3f}"


def _same(a, b, loose=(), rel=0.02):
    """Do two parameter dicts hold the same gear?  Keys in `loose` within `rel`."""
    if set(a) != set(b):
        return False
    for k, va in a.items():
        vb = b[k]
        if isinstance(va, (int, float)) and isinstance(vb, (int, float)) \
                and not isinstance(va, bool):
            tol = rel if k in loose else 1e-9
            if not math.isclose(float(va), float(vb), rel_tol=tol, abs_tol=1e-12):
                return False
        elif va != vb:
            return False
    return True


def _result(run):
    return run.as_result()


class LessonsView(pn.viewable.Viewer):
    """Guided steps that ask, driving the dashboard's state.

    Parameters
    ----------
    state : app.state.DashboardState
        The dashboard's session state; a step calls ``state.apply_preset``.
    on_focus : callable, optional
        ``on_focus(signal)`` with the focus signal of every step loaded, and
        ``on_focus(None)`` when the lessons are left.
    on_pin : callable, optional
        ``on_pin(params, scenario)`` to pin a lesson's second run (GearboxParams),
        ``on_pin(None, None)`` to unpin the one a lesson pinned.
    lessons : gearcore.lessons.Lessons, optional
        The lessons (default: `configured_lessons`).
    width, height : int
        Size of the text box. [px]
    """

    lesson = param.Selector(default=None, objects=[], check_on_set=True,
                            doc="The id of the current lesson.")
    active = param.Boolean(default=False, doc="A lesson is loaded.")
    focus = param.String(default=None, allow_None=True,
                         doc="Signal of the plot that matters (Kd, Da, Dv, Kd1, Ad) or None.")
    window = param.Tuple(default=None, length=3, allow_None=True,
                         doc="Zoom of the focus plot: (t0, t1, x_unit), x_unit 'T' or 'ms', "
                             "or None.")
    generation = param.Integer(default=0, doc="state.generation right after the step was loaded.")
    done = param.List(default=[], item_type=str, doc="Ids of the lessons whose task was revealed.")
    teacher = param.Boolean(default=False, doc="Show the teachers' notes.")

    def __init__(self, state, on_focus=None, on_pin=None, lessons=None, width=340, height=300,
                 **params):
        super().__init__(**params)
        self.state = state
        self._on_focus = on_focus
        self._on_pin = on_pin
        self._following = False
        self._width = width
        file_problem = ""
        if lessons is None:
            lessons, file_problem = configured_lessons()
        self._task = None  # the task's progress: see _reset_task
        self._pinned = None  # the params dict of the run the lesson pinned (or asked for)
        self._pin_wanted = None  # (GearboxParams-changes, generation) to pin once shown
        self._build(width, height)
        self._set_lessons(lessons)
        if file_problem:
            self._file.object = f"<div class='gc-small gc-err'>{esc(file_problem)}</div>"
        self._refresh()
        state.param.watch(self._on_state_request, ["generation"])
        state.param.watch(self._on_run, ["run", "reference"])

    # -- public ----------------------------------------------------------------
    @property
    def lessons(self):
        return self._lessons

    @property
    def names(self):
        """The lessons' ids, in order."""
        return list(self.param.lesson.objects)

    @property
    def index(self):
        return self.names.index(self.lesson)

    @property
    def current(self):
        """The current lesson (a dict, see docs/lessons.md)."""
        return self._lessons.by_id(self.lesson)

    @property
    def text(self):
        return self._text.object

    def start(self, event=None):
        """Load the current step (again: undoes changes made to its parameters)."""
        self._load()

    def go(self, name):
        """Load the step `name`; False (nothing changes) if it is not a lesson."""
        if name not in self.names:
            return False
        if name == self.lesson:
            self._load()
        else:
            self.lesson = name  # the watcher loads it
        return True

    def next(self, event=None):
        i = self.index
        if i + 1 >= len(self.names):
            return False
        return self.go(self.names[i + 1])

    def previous(self, event=None):
        i = self.index
        if i == 0:
            return False
        return self.go(self.names[i - 1])

    def leave(self, event=None):
        """Leave the lessons: no focus, no window; the parameters stay as they are."""
        was = self.active or self.focus is not None
        self.param.update(active=False, focus=None, window=None)
        self._reset_task()
        self._refresh()
        if was and self._on_focus is not None:
            self._on_focus(None)

    def show(self, name):
        """Show step `name` as loaded, without asking for its parameters (a link's view)."""
        self._following = True
        try:
            self.lesson = name
            self._show(name)
        finally:
            self._following = False

    def set_done(self, text):
        """The `done` list from the address's text ('fig9,fig13'); unknown ids are dropped.
        Returns the ids dropped."""
        ids = [t for t in str(text).split(",") if t]
        known = [n for n in self.names if n in ids]
        self.done = known
        self._refresh()
        return [t for t in ids if t not in self.names]

    def use_lessons(self, lessons):
        """Replace the lessons (a teacher's file): the lessons are left, progress cleared."""
        if self.active:
            self.leave()
        self._set_lessons(lessons)
        self._refresh()

    # -- the task: predict, change, reveal -------------------------------------
    def predict(self, key):
        """Choose the prediction `key` (a choice's key: 'higher', 'lower', 'same' or the
        range's number as text)."""
        labels = {c["key"]: c["label"] for c in self._choices()}
        self._predict.value = labels[key]

    def apply_change(self, event=None):
        """Lock the prediction and measure the run before the change; with ``by: button``
        make the change (and pin the reference again with it)."""
        t, lesson = self._task, self.current
        if t is None or t["phase"] != "predicted" or not self._ready_before():
            return False
        task = lesson["task"]
        t["before"] = L.measure(task["measure"], _result(self.state.run), self._ref_result())
        t["before_params"] = dict(self.state.run.params)
        t["phase"] = "changing"
        change = task["change"]
        if change and change["by"] == "button":
            if lesson.get("pin"):  # set first: the run may be back before set_params returns
                self._pin_wanted = (dict(lesson["pin"]["params"], **change["params"]),
                                    self.state.generation + 1)
            if not self.state.set_params(**change["params"]):
                self._pin_wanted = None
        self._refresh()
        return True

    def reveal(self, event=None):
        """Measure the run shown and say whether the prediction held."""
        t, lesson = self._task, self.current
        if t is None or not self._ready_after():
            return False
        task = lesson["task"]
        after = L.measure(task["measure"], _result(self.state.run), self._ref_result())
        held, outcome = L.judge(task["predict"], t["choice"], after, t.get("before"))
        t.update(after=after, held=held, outcome=outcome, phase="revealed")
        if self.lesson not in self.done:
            self.done = [n for n in self.names if n in self.done or n == self.lesson]
        self._refresh()
        return True

    @property
    def revealed(self):
        """The reveal of the current task: dict(before, after, held, outcome) or None."""
        t = self._task
        if t is None or t["phase"] != "revealed":
            return None
        return {k: t.get(k) for k in ("before", "after", "held", "outcome", "choice")}

    # -- internals -------------------------------------------------------------
    def _set_lessons(self, lessons):
        self._lessons = lessons
        ids = lessons.ids
        self._following = True
        try:
            self.param.lesson.objects = ids
            self.lesson = ids[0]
        finally:
            self._following = False
        self._select.options = {_option(les): les["id"] for les in lessons}
        self._select.value = self.lesson
        self.done = []
        self._reset_task()

    def _on_select(self, event):
        if event.new in self.names and event.new != self.lesson:
            self.lesson = event.new

    @param.depends("lesson", watch=True)
    def _lesson_changed(self):
        if self._select.value != self.lesson:
            self._select.value = self.lesson
        self._task = None  # the task of the lesson before
        if not self._following:
            self._load()

    @param.depends("teacher", watch=True)
    def _teacher_changed(self):
        self._refresh()

    def _load(self):
        lesson = self.current
        self._task = None
        if not self._following:
            self.state.apply_preset(lesson["preset"])
            if self.state.scenario != lesson["scenario"]:
                self.state.scenario = lesson["scenario"]
            if lesson["params"]:
                self.state.set_params(**lesson["params"])
        self._show(lesson["id"])

    def _show(self, name):
        lesson = self._lessons.by_id(name)
        focus = lesson["focus"]
        self.param.update(active=True, focus=focus, window=focus_window(lesson),
                          generation=self.state.generation)
        self._reset_task()
        self._pin_wanted = (lesson["pin"]["params"], self.generation) if lesson["pin"] else None
        if not lesson["pin"] and self._pinned is not None:
            self._pinned = None
            if self._on_pin is not None:
                self._on_pin(None, None)
        self._draw()
        self._refresh()
        if self._on_focus is not None:
            self._on_focus(focus)
        self._on_run()

    def _reset_task(self):
        task = self.current.get("task") if self.active else None
        self._task = None if task is None else {"phase": "ask", "choice": None}
        self._predict.value = None

    def _choices(self):
        task = self.current.get("task") or {}
        return (task.get("predict") or {}).get("choices", [])

    def _on_predict(self, event):
        t = self._task
        if t is None or t["phase"] not in ("ask", "predicted"):
            return
        keys = {c["label"]: c["key"] for c in self._choices()}
        t["choice"] = keys.get(event.new)
        t["phase"] = "predicted" if t["choice"] is not None else "ask"
        self._refresh()

    def _lesson_params(self):
        return L.lesson_params(self.current)

    def _target_params(self):
        """The parameters of the run the reveal reads: after the change, else the lesson's."""
        lesson = self.current
        p = self._lesson_params()
        change = (lesson["task"] or {}).get("change")
        if change:
            p = p.copy(**change["params"])
        return p

    def _shown(self, target, loose=()):
        run = self.state.run
        return (run is not None and run.generation >= self.generation
                and run.scenario == self.current["scenario"]
                and _same(run.params, target.to_dict(), loose))

    def _ref_ok(self, target):
        """The pinned run belongs to `target` (or the measure needs none)."""
        lesson = self.current
        if lesson["task"]["measure"]["kind"] != "disturbed_periods":
            return True
        ref, run = self.state.reference, self.state.run
        if ref is None or run is None:
            return False
        want = target.copy(**lesson["pin"]["params"]).to_dict()
        want["A"] = ref.params.get("A")
        return _same(ref.params, want)

    def _ref_result(self):
        ref = self.state.reference
        return _result(ref) if ref is not None else None

    def _ready_before(self):
        p = self._lesson_params()
        return self._shown(p) and self._ref_ok(p)

    def _ready_after(self):
        t = self._task
        task = self.current["task"]
        if task.get("change"):
            if t["phase"] != "changing":
                return False
            loose = tuple(task["change"]["params"]) if task["change"]["by"] == "student" else ()
            target = self._target_params()
            return self._shown(target, loose) and self._ref_ok(target)
        return t["phase"] == "predicted" and self._ready_before()

    def _on_run(self, *events):
        """A run or a pinned run arrived: pin the lesson's second run, update the task."""
        run = self.state.run
        if self.active and self._pin_wanted is not None and run is not None:
            changes, gen = self._pin_wanted
            if run.generation >= gen:
                self._pin_wanted = None
                A = run.meta.get("A")
                p = gearcore.GearboxParams.from_dict(run.params).copy(**changes)
                if "A" not in changes and A is not None:
                    p = p.copy(A=float(A))
                self._pinned = p.to_dict()
                if self._on_pin is not None:
                    self._on_pin(p, run.scenario)
        if self._task is not None:
            self._refresh_task()

    def _on_state_request(self, event):
        """The dashboard's own preset choice: follow a lesson of that preset, leave on any
        other (a task's change keeps the preset and the lesson)."""
        if not self.active or self.state.preset == self.current["preset"]:
            return
        same = [les["id"] for les in self._lessons
                if les["preset"] == self.state.preset and not les["params"]]
        if same:
            self._following = True
            try:
                self.lesson = same[0]
                self._load()
            finally:
                self._following = False
        else:
            self.leave()

    # -- the error function drawing --------------------------------------------
    def _draw(self):
        lesson = self.current
        spec = lesson.get("draw")
        if not self.active or spec is None:
            self._drawing_box.visible = False
            return
        from bokeh.layouts import row
        from bokeh.models import Range1d
        from bokeh.plotting import figure

        from gearcore.plotting import LINE_COLOR, REF_COLOR

        base = self._lesson_params()
        vary = spec.get("vary")
        runs = [(None, base)] if not vary else \
            [(f"{vary['param']} = {v:g}", base.copy(**{vary["param"]: v})) for v in vary["values"]]
        steady = lesson["scenario"] == "steady"
        offset = 60.0 if steady else 0.0  # the steady record meets tooth 0 at t = 60 T
        alike = all(p.r == 0 and not p.faults for _, p in runs)
        periods = 4 if alike else int(base.z1)
        width = self._width if len(runs) == 1 else (self._width - 10) // len(runs)
        curves = []
        for label, p in runs:
            x, er, _ = L.error_function_revolution(p)
            m = x < periods
            ref = None
            if lesson.get("pin") and not vary:
                xr, err_, _ = L.error_function_revolution(p.copy(**lesson["pin"]["params"]))
                ref = (xr[m] + offset, err_[m])
            curves.append((label, x[m] + offset, er[m], ref))
        lo = min(min(c[2].min(), c[3][1].min() if c[3] else np.inf) for c in curves)
        hi = max(max(c[2].max(), c[3][1].max() if c[3] else -np.inf) for c in curves)
        pad = 0.1 * (hi - lo or 1.0)
        figs = []
        for k, (label, x, er, ref) in enumerate(curves):
            title = (f"E_r, {label}" if label else
                     "Tooth error function E_r, from the parameters")
            fig = figure(width=width, height=150 if len(runs) == 1 else 135, tools="",
                         toolbar_location=None, x_range=Range1d(float(x[0]), float(x[-1])),
                         y_range=Range1d(lo - pad, hi + pad), title=title,
                         min_border_left=40 if k == 0 else 8, min_border_right=4,
                         name=f"lesson-er-{k}")
            fig.title.text_font_size = "11px"
            if ref is not None:
                fig.line(ref[0], ref[1], color=REF_COLOR, line_width=1.5,
                         legend_label=lesson["pin"]["label"])
            fig.line(x, er, color=LINE_COLOR, line_width=1.3)
            if ref is not None:
                fig.legend.label_text_font_size = "10px"
                fig.legend.location = "bottom_right"
                fig.legend.padding = 2
            fig.xaxis.axis_label = "t/T" if steady else "mesh periods of one revolution [T]"
            fig.xaxis.axis_label_text_font_size = "10px"
            fig.yaxis.axis_label = "E_r [µm]" if k == 0 else None
            fig.yaxis.axis_label_text_font_size = "10px"
            if k > 0:
                fig.yaxis.major_label_text_font_size = "0px"
            figs.append(fig)
        self._drawing.object = row(*figs) if len(figs) > 1 else figs[0]
        self._drawing_box.visible = True

    # -- layout -----------------------------------------------------------------
    def _build(self, width, height):
        self._text = pn.pane.HTML("", width=width, height=height, margin=(4, 5),
                                  stylesheets=[_CSS], css_classes=["gc-lessons-text"])
        self._select = pn.widgets.Select(label="", width=width - 10, margin=(4, 5))
        self._select.param.watch(self._on_select, "value")
        self._prev = pn.widgets.Button(label="◀ Previous", width=100, margin=(4, 5))
        self._next = pn.widgets.Button(label="Next ▶", width=100, margin=(4, 5))
        self._start = pn.widgets.Button(label="Start", color="primary", width=110,
                                        margin=(4, 5))
        self._leave = pn.widgets.Button(label="Leave lessons", width=width - 10, margin=(4, 5))
        self._prev.on_click(self.previous)
        self._next.on_click(self.next)
        self._start.on_click(self.start)
        self._leave.on_click(self.leave)
        self._progress = pn.pane.HTML("", width=width, margin=(0, 5), stylesheets=[_SMALL_CSS],
                                      css_classes=["gc-lessons-progress"])
        self._drawing = pn.pane.Bokeh(None, margin=(2, 5))
        # (visibility on a box around it: the pane takes `visible` from the Bokeh object)
        self._drawing_box = pn.Column(self._drawing, visible=False, margin=0,
                                      css_classes=["gc-lesson-drawing"])
        # the task
        self._question = pn.pane.HTML("", width=width, margin=(4, 5), stylesheets=[_SMALL_CSS],
                                      css_classes=["gc-lesson-task"])
        self._predict = pn.widgets.RadioBoxGroup(options=[], value=None, inline=False,
                                                 width=width - 10, margin=(0, 10),
                                                 css_classes=["gc-lesson-predict"])
        self._predict.param.watch(self._on_predict, "value")
        self._apply = pn.widgets.Button(label="Apply the change", color="primary",
                                        width=width - 10, margin=(4, 5),
                                        css_classes=["gc-lesson-apply"])
        self._apply.on_click(self.apply_change)
        self._reveal = pn.widgets.Button(label="Reveal: measure the run", color="success",
                                         width=width - 10, margin=(4, 5),
                                         css_classes=["gc-lesson-reveal"])
        self._reveal.on_click(self.reveal)
        self._answer = pn.pane.HTML("", width=width, margin=(4, 5), stylesheets=[_SMALL_CSS],
                                    css_classes=["gc-lesson-answer"])
        self._task_box = pn.Column(self._question, self._predict, self._apply, self._reveal,
                                   self._answer, visible=False, width=width + 10,
                                   css_classes=["gc-lesson-taskbox"])
        # teachers
        self._teacher = pn.widgets.Checkbox(label="Show the teachers' notes", margin=(4, 5),
                                            css_classes=["gc-lesson-teacher"])
        self._teacher.link(self, value="teacher")
        self._upload = ChunkedUpload(on_file=self._on_file, on_too_large=self._file_too_large,
                                     max_bytes=L.MAX_LESSONS_FILE_BYTES, width=width - 10,
                                     css_classes=["gc-lessons-load"])
        self._file = pn.pane.HTML("", width=width, margin=(0, 5), stylesheets=[_SMALL_CSS],
                                  css_classes=["gc-lessons-file"])
        teachers = pn.Card(
            pn.pane.HTML("<div class='gc-small'>A lessons file (YAML, see the project's "
                         "lessons guide) replaces these lessons on this page; check one first "
                         "with <code>gearcore lessons --check FILE</code>.</div>",
                         width=width, margin=(0, 5), stylesheets=[_SMALL_CSS]),
            self._upload, self._file, title="Teachers: your own lessons", collapsed=True,
            width=width + 10, margin=(6, 0), css_classes=["gc-lessons-teachers"])
        self._layout = pn.Column(
            self._select, pn.Row(self._prev, self._start, self._next, width=width),
            self._progress, self._drawing_box, self._text, self._task_box, self._leave,
            self._teacher, teachers, width=width + 10, css_classes=["gc-lessons"])

    def _on_file(self, name, data):
        shown = plain_html(name)
        try:
            lessons = L.load_text(data, name)
        except L.LessonsFileError as exc:
            items = "".join(f"<li>{esc(p)}</li>" for p in exc.problems[:12])
            more = (f"<li>… and {len(exc.problems) - 12} more</li>"
                    if len(exc.problems) > 12 else "")
            self._file.object = (f"<div class='gc-small gc-err'><b>{shown} was refused</b> "
                                 f"({len(exc.problems)} mistake"
                                 f"{'s' * (len(exc.problems) != 1)}); nothing was changed:"
                                 f"<ul style='margin:2px 0 0 16px;padding:0'>{items}{more}"
                                 "</ul></div>")
            return
        self.use_lessons(lessons)
        tasks = sum(1 for les in lessons if les["task"])
        self._file.object = (f"<div class='gc-small'><b>{shown}</b>: {len(lessons)} lessons, "
                             f"{tasks} with a task, loaded on this page.</div>")

    def _file_too_large(self, name, nbytes):
        self._file.object = (f"<div class='gc-small gc-err'>{plain_html(name)} is over "
                             f"{L.MAX_LESSONS_FILE_BYTES} bytes; a lessons file may have at most "
                             f"{L.MAX_LESSONS_FILE_BYTES} bytes. Nothing was changed.</div>")

    def _refresh(self):
        i, n = self.index, len(self.names)
        lesson = self.current
        text = (lesson_text(lesson, i, n, self.teacher) if self.active
                else _intro_text(self._lessons, i))
        if self._text.object != text:
            self._text.object = text
        self._prev.disabled = not self.active or i == 0
        self._next.disabled = not self.active or i == n - 1
        self._start.label = "Load again" if self.active else "Start"
        self._leave.disabled = not self.active
        if not self.active:
            self._drawing_box.visible = False
        # progress: a dot per lesson, filled when its task was revealed
        asks = [les["id"] for les in self._lessons if les["task"]]
        dots = "".join(
            f"<span class='{'d' if les['id'] in self.done else ('t' if les['task'] else 'n')}"
            f"{' c' if self.active and k == i else ''}' title='{esc(les['title'])}'></span>"
            for k, les in enumerate(self._lessons))
        where = f"Lesson {i + 1} of {n}" if self.active else f"{n} lessons"
        self._progress.object = (f"<div class='gc-small'><b>{where}</b> · tasks done: "
                                 f"{len([d for d in self.done if d in asks])} of {len(asks)}"
                                 f"<div class='gc-dots'>{dots}</div></div>")
        self._refresh_task()

    def _refresh_task(self):
        t = self._task
        self._task_box.visible = t is not None
        if t is None:
            return
        task = self.current["task"]
        if task is None:
            self._task = None
            self._task_box.visible = False
            return
        change = task.get("change")
        labels = [c["label"] for c in self._choices()]
        if list(self._predict.options) != labels:
            self._predict.options = labels
        self._predict.disabled = t["phase"] not in ("ask", "predicted")
        what = L.measure_label(task["measure"])
        q = [f"<p><b>Predict:</b> {esc(task['question'])}</p>",
             f"<p class='gc-lesson-note'>Measured from the run: {esc(what)}.</p>"]
        self._question.object = "<div class='gc-small'>" + "".join(q) + "</div>"
        # the change
        self._apply.visible = change is not None and t["phase"] in ("ask", "predicted")
        if change is not None:
            self._apply.label = ("Apply the change: " + _changes_text(change["params"])
                                 if change["by"] == "button"
                                 else "My prediction is made: I will make the change")
            self._apply.disabled = t["phase"] != "predicted" or not self._ready_before()
        ready = t["phase"] != "revealed" and self._ready_after()
        self._reveal.visible = t["phase"] != "revealed"
        self._reveal.disabled = not ready
        self._answer.object = self._answer_html(t, task, change, ready)

    def _answer_html(self, t, task, change, ready):
        if t["phase"] == "ask":
            return "<div class='gc-small'><i>Choose your prediction first.</i></div>"
        if t["phase"] == "predicted" and not self._ready_before():
            return "<div class='gc-small'><i>Waiting for the lesson's run…</i></div>"
        if t["phase"] == "changing" and not ready:
            if change["by"] == "student":
                extra = f" {esc(change['text'])}" if change["text"] else ""
                return (f"<div class='gc-small'><b>Now make the change:</b> "
                        f"{esc(_changes_text(change['params']))}.{extra} The reveal opens when "
                        "its run is shown.</div>")
            return "<div class='gc-small'><i>Solving the changed run…</i></div>"
        if t["phase"] != "revealed":
            return ""
        spec = task["measure"]
        what = L.measure_label(spec)
        label = {c["key"]: c["label"] for c in self._choices()}
        parts = []
        if t.get("before") is not None:
            parts.append(f"{esc(what)}: <b>{_fmt(spec, t['before'])}</b> before the change, "
                         f"<b class='gc-lesson-after'>{_fmt(spec, t['after'])}</b> after it "
                         f"({esc(_changes_text(change['params']))}).")
        else:
            parts.append(f"{esc(what)}: <b class='gc-lesson-after'>{_fmt(spec, t['after'])}</b>.")
        outcome = label.get(t["outcome"], "none of the choices")
        verdict = ("<span class='gc-held'>Your prediction held.</span>" if t["held"] else
                   "<span class='gc-missed'>Your prediction did not hold.</span>")
        parts.append(f"You predicted “{esc(label.get(t['choice'], ''))}”; the run says "
                     f"“{esc(outcome)}”. {verdict}")
        if task["explain"]:
            parts.append(esc(task["explain"]))
        return "<div class='gc-small gc-lesson-reveal-text'>" + "".join(
            f"<p>{p}</p>" for p in parts) + "</div>"

    def __panel__(self):
        return self._layout


def _changes_text(params):
    """'C_s = 0 N m s/rad, r = 1': a change in words, with units."""
    out = []
    for k, v in params.items():
        unit = gearcore.GearboxParams.unit(k)
        unit = f" {unit}" if unit and unit != "-" else ""
        val = f"{v:g}" if isinstance(v, (int, float)) and not isinstance(v, bool) else str(v)
        out.append(f"{k} = {val}{unit}")
    return ", ".join(out)
