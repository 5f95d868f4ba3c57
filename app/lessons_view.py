"""Lessons in the dashboard: guided steps that ask, from a lessons data file (docs/lessons.md).

`LessonsView` walks through a `gearcore.studies.lessons.Lessons` (by default the
package's own, one per figure of the paper, gearcore/studies/data/lessons.yaml; a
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
from the run shown (`gearcore.studies.lessons.measure`) and says whether the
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

The pane's parts live beside it: the lessons' words in `app.lesson_text`, a
task's round in `app.lesson_round`, the drawing of E_r in `app.lesson_drawing`
and the teacher's file in `app.lesson_files`.
"""


from __future__ import annotations

import panel as pn
import param

from .lesson_drawing import LessonDrawing
from .lesson_files import LESSONS_ENV, LessonFiles, configured_lessons
from .lesson_pin import LessonPin
from .lesson_round import LessonRound
from .lesson_text import (CSS, SMALL_CSS, focus_window, intro_text, lesson_text, option_label,
                          plot_name, progress_html)

__all__ = ["LessonsView", "lesson_text", "focus_window", "plot_name", "configured_lessons",
           "LESSONS_ENV"]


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
    lessons : gearcore.studies.lessons.Lessons, optional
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
        self._pin = LessonPin(on_pin)
        self._following = False
        file_problem = ""
        if lessons is None:
            lessons, file_problem = configured_lessons()
        self._round = LessonRound(self, self._refresh, width)
        self._drawn = LessonDrawing(width)
        self._files = LessonFiles(self.use_lessons, width)
        self._build(width, height)
        self._set_lessons(lessons)
        if file_problem:
            self._files.problem(file_problem)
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
        self._round.reset()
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

    # -- the task: predict, change, reveal (app.lesson_round) ------------------
    def predict(self, key):
        """Choose the prediction `key` (a choice's key: 'higher', 'lower', 'same' or the
        range's number as text)."""
        self._round.predict(key)

    def apply_change(self, event=None):
        """Lock the prediction and measure the run before the change; with ``by: button``
        make the change (and pin the reference again with it)."""
        lesson = self.current
        if not self._round.lock():
            return False
        change = lesson["task"]["change"]
        if change and change["by"] == "button":
            self._pin.change(self.state, lesson, change["params"])
        self._refresh()
        return True

    def reveal(self, event=None):
        """Measure the run shown and say whether the prediction held."""
        if not self._round.measure():
            return False
        if self.lesson not in self.done:
            self.done = [n for n in self.names if n in self.done or n == self.lesson]
        self._refresh()
        return True

    @property
    def revealed(self):
        """The reveal of the current task: dict(before, after, held, outcome) or None."""
        return self._round.revealed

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
        self._select.options = {option_label(les): les["id"] for les in lessons}
        self._select.value = self.lesson
        self.done = []
        self._round.reset()

    def _on_select(self, event):
        if event.new in self.names and event.new != self.lesson:
            self.lesson = event.new

    @param.depends("lesson", watch=True)
    def _lesson_changed(self):
        if self._select.value != self.lesson:
            self._select.value = self.lesson
        self._round.task = None  # the task of the lesson before
        if not self._following:
            self._load()

    @param.depends("teacher", watch=True)
    def _teacher_changed(self):
        self._refresh()

    def _load(self):
        lesson = self.current
        self._round.task = None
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
        self._round.reset()
        self._pin.load(lesson, self.generation)
        self._drawn.draw(lesson)
        self._refresh()
        if self._on_focus is not None:
            self._on_focus(focus)
        self._on_run()

    def _on_run(self, *events):
        """A run or a pinned run arrived: pin the lesson's second run, update the task."""
        if self.active:
            self._pin.shown(self.state.run)
        if self._round.task is not None:
            self._round.refresh()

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

    # -- layout -----------------------------------------------------------------
    def _build(self, width, height):
        self._text = pn.pane.HTML("", width=width, height=height, margin=(4, 5),
                                  stylesheets=[CSS], css_classes=["gc-lessons-text"])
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
        self._progress = pn.pane.HTML("", width=width, margin=(0, 5), stylesheets=[SMALL_CSS],
                                      css_classes=["gc-lessons-progress"])
        self._apply, self._reveal = self._round.apply, self._round.reveal
        self._apply.on_click(self.apply_change)
        self._reveal.on_click(self.reveal)
        self._task_box, self._answer = self._round.box, self._round.answer
        self._drawing, self._drawing_box = self._drawn.pane, self._drawn.box
        self._teacher = pn.widgets.Checkbox(label="Show the teachers' notes", margin=(4, 5),
                                            css_classes=["gc-lesson-teacher"])
        self._teacher.link(self, value="teacher")
        self._file, self._on_file = self._files.file, self._files.on_file
        self._layout = pn.Column(
            self._select, pn.Row(self._prev, self._start, self._next, width=width),
            self._progress, self._drawing_box, self._text, self._task_box, self._leave,
            self._teacher, self._files.card, width=width + 10, css_classes=["gc-lessons"])

    def _refresh(self):
        i, n = self.index, len(self.names)
        lesson = self.current
        text = (lesson_text(lesson, i, n, self.teacher) if self.active
                else intro_text(self._lessons, i))
        if self._text.object != text:
            self._text.object = text
        self._prev.disabled = not self.active or i == 0
        self._next.disabled = not self.active or i == n - 1
        self._start.label = "Load again" if self.active else "Start"
        self._leave.disabled = not self.active
        if not self.active:
            self._drawn.hide()
        self._progress.object = progress_html(self._lessons, self.done, i, self.active)
        self._round.refresh()

    def __panel__(self):
        return self._layout

