"""Lessons in the dashboard: a guided sequence through the paper's figures (docs/paper.md).

`LessonsView` walks through `gearcore.paper.FIGURE_PRESETS` in the paper's
order (Fig. 2 to Fig. 17, 13 steps).  Loading a step

- calls ``state.apply_preset(name)`` on the dashboard's `DashboardState`, so
  the parameters, the scenario and (after the solve) the plots follow;
- shows the step (``Lesson 3 of 13: Fig. 4``), the figure and its caption in
  bold, the lesson paragraph and a line ``Look at: ...`` naming the plot that
  matters (the preset's ``focus``, with its symbol, meaning and unit from
  `gearcore.plotting.PANELS`);
- points at that plot: ``on_focus(signal)`` is called and the `focus`
  parameter is set; leaving the lessons calls ``on_focus(None)`` and sets
  `focus` to None.

Parameters the dashboard can watch
----------------------------------
``focus``
    The signal of the plot that matters (``"Kd"``, ``"Da"``, ``"Dv"``,
    ``"Kd1"`` or ``"Ad"``), or None outside the lessons.
``window``
    The zoom of the focus plot in the paper's figure, as
    ``(t0, t1, x_unit)`` in the dashboard's x units (`DashboardState.x_unit`):
    ``"T"`` means t/T, time from the start of the run in mesh periods (the
    steady run starts recording at t = 50 T), ``"ms"`` milliseconds from the
    start of the run.  None when the figure shows the focus signal unzoomed
    (the whole run or period).  It is the first panel of the preset that shows
    the focus signal with a window; a window given in seconds is converted to
    ms, as `gearcore.render` does for the still images.
``generation``
    ``state.generation`` right after the step was loaded: the number of the
    request whose run the step is about; zoom to `window` when a run of this
    generation (or newer) is shown.  Set together with `focus`, `window` and
    `active` in one update, and it changes on every load (also when two
    consecutive steps have the same focus and window), so watching it alone
    is enough.
``active``
    True while a lesson is loaded.

If the dashboard's own preset choice switches to another figure preset during
the lessons, the lessons follow it (without a second solve); any other
preset, such as ``default``, leaves the lessons.

The view is light: five buttons and selects and one fixed-size HTML pane whose
``object`` is replaced (its box scrolls inside itself, so a longer text never
moves the rest of the page).
"""

from __future__ import annotations

import html

import panel as pn
import param

from gearcore.paper import FIGURE_PRESETS, figure_names
from gearcore.plotting import PANELS

__all__ = ["LessonsView", "lesson_text", "focus_window", "plot_name"]

_PLOTS = {name: (sym, unit, meaning) for name, sym, unit, meaning in PANELS}
_CSS = """
:host { overflow-y: auto; border: 1px solid #d8dde6; border-radius: 4px; }
.gc-lesson { font-size: 13px; line-height: 1.35; padding: 6px 8px; }
.gc-lesson p { margin: 0 0 6px 0; }
.gc-lesson-step { color: #1f4e9c; font-weight: 600; margin-bottom: 4px; }
.gc-lesson-look { border-left: 3px solid #e67e22; padding-left: 6px; }
.gc-lesson-note { color: #555; font-size: 12px; }
"""


def plot_name(signal):
    """'K_d, dynamic factor F/F_nom [-]': the dashboard's name of a plot, with its unit."""
    sym, unit, meaning = _PLOTS[signal]
    return f"{sym}, {meaning} [{unit}]"


def focus_window(name):
    """The zoom of the focus plot of preset `name`: ``(t0, t1, x_unit)`` or None.

    x_unit is ``"T"`` (t/T from the start of the run) or ``"ms"``; see the
    module doc, ``window``.
    """
    entry = FIGURE_PRESETS[name]
    for panel in entry["panels"]:
        if panel["signal"] != entry["focus"] or panel.get("window") is None:
            continue
        t0, t1 = (float(v) for v in panel["window"])
        unit = panel.get("window_unit")
        if unit == "T":
            return (t0, t1, "T")
        if unit == "s":
            return (t0 * 1e3, t1 * 1e3, "ms")
        raise ValueError(f"Preset '{name}': panel window_unit = {unit!r}; allowed: 'T' or 's'.")
    return None


def _focus_panel(entry):
    """The first panel showing the focus signal with a window, else the first showing it."""
    mine = [p for p in entry["panels"] if p["signal"] == entry["focus"]]
    zoomed = [p for p in mine if p.get("window") is not None]
    return (zoomed or mine or [None])[0]


def _where(entry, window):
    """' (the panel "(d) Δa, period 4" of the figure: t = 3000 to 3009.18 ms)' or ''."""
    panel = _focus_panel(entry)
    if panel is None:
        return ""
    if window is None:
        span = f"operating period {panel['period']}" if panel.get("period") else "the whole run"
    else:
        t0, t1, unit = window
        span = f"t/T = {t0:.6g} to {t1:.6g}" if unit == "T" else f"t = {t0:.6g} to {t1:.6g} ms"
    return f" (the figure's panel “{panel['label']}”: {span})"


def _notes(entry):
    notes = []
    if entry.get("sweep"):
        sw = entry["sweep"]
        notes.append(f"The figure itself is a sweep of steady runs over {sw['param']} "
                     f"({len(sw['values'])} values, {len(sw['modes'])} error modes); the plots "
                     "show one run of it. The Sweep view's “Fig. 5” button draws the curves.")
    if entry.get("variants"):
        labels = ", ".join(v["label"] for v in entry["variants"])
        notes.append(f"The paper's figure shows {labels}; this step loads the preset's own "
                     "values: change the parameter to see the others.")
    if entry.get("reference"):
        notes.append(f"The paper's figure draws the {entry['reference']['label']} in grey beside "
                     "this run; pin a run of it as the reference to do the same here.")
    return notes


def _option(name, length=60):
    """'Fig. 4: A run made unstable by tooth errors: the…': a lesson in the Select."""
    entry = FIGURE_PRESETS[name]
    text = f"{entry['figure']}: {entry['caption']}"
    return text if len(text) <= length else text[:length - 1].rstrip() + "…"


def lesson_text(name, index=None):
    """The HTML the lessons pane shows for preset `name` (step `index` counted from 0)."""
    names = figure_names()
    if index is None:
        index = names.index(name)
    entry = FIGURE_PRESETS[name]

    def esc(text):
        return html.escape(text, quote=False)

    parts = [
        f"<div class='gc-lesson-step'>Lesson {index + 1} of {len(names)}: "
        f"{esc(entry['figure'])}</div>",
        f"<p><b>{esc(entry['figure'])}: {esc(entry['caption'])}</b></p>",
        f"<p>{esc(entry['lesson'])}</p>",
        f"<p class='gc-lesson-look'><b>Look at:</b> {esc(plot_name(entry['focus']))}"
        f"{esc(_where(entry, focus_window(name)))}</p>",
    ]
    parts += [f"<p class='gc-lesson-note'>{esc(n)}</p>" for n in _notes(entry)]
    return "<div class='gc-lesson'>" + "".join(parts) + "</div>"


def _intro_text(name, index):
    names = figure_names()
    entry = FIGURE_PRESETS[name]
    return ("<div class='gc-lesson'>"
            f"<div class='gc-lesson-step'>{len(names)} lessons, Fig. 2 to Fig. 17</div>"
            "<p>Each lesson loads the parameters of one of the paper's figures, says what the "
            "figure shows and which plot to look at.</p>"
            f"<p>Chosen: lesson {index + 1}, {html.escape(entry['figure'], quote=False)}. "
            "Press <b>Start</b> to load it, or choose another.</p></div>")


class LessonsView(pn.viewable.Viewer):
    """A guided sequence through the paper's figures, driving the dashboard's state.

    Parameters
    ----------
    state : app.state.DashboardState
        The dashboard's session state; a step calls ``state.apply_preset``.
    on_focus : callable, optional
        ``on_focus(signal)`` with the focus signal of every step loaded
        (``"Kd"``, ``"Da"``, ``"Dv"``, ``"Kd1"`` or ``"Ad"``), and
        ``on_focus(None)`` when the lessons are left.
    width, height : int
        Size of the text box. [px]
    """

    lesson = param.Selector(default=figure_names()[0], objects=figure_names(),
                            doc="The figure preset of the current step, in the paper's order.")
    active = param.Boolean(default=False, doc="A lesson is loaded.")
    focus = param.String(default=None, allow_None=True,
                         doc="Signal of the plot that matters (Kd, Da, Dv, Kd1, Ad) or None.")
    window = param.Tuple(default=None, length=3, allow_None=True,
                         doc="Zoom of the focus plot: (t0, t1, x_unit), x_unit 'T' or 'ms', "
                             "or None.")
    generation = param.Integer(default=0, doc="state.generation right after the step was loaded.")

    def __init__(self, state, on_focus=None, width=340, height=300, **params):
        super().__init__(**params)
        self.state = state
        self._on_focus = on_focus
        self._following = False
        self._build(width, height)
        self._refresh()
        state.param.watch(self._on_state_request, ["generation"])

    # -- public ----------------------------------------------------------------
    @property
    def names(self):
        """The lessons' preset names, in the paper's order."""
        return list(self.param.lesson.objects)

    @property
    def index(self):
        """Number of the current step, counted from 0."""
        return self.names.index(self.lesson)

    @property
    def text(self):
        """The HTML shown in the text box."""
        return self._text.object

    def start(self, event=None):
        """Load the current step (again: undoes changes made to its parameters)."""
        self._load()

    def go(self, name):
        """Load the step of preset `name`; False (nothing changes) if it is not a lesson."""
        if name not in self.names:
            return False
        if name == self.lesson:
            self._load()
        else:
            self.lesson = name  # the watcher loads it
        return True

    def next(self, event=None):
        """Load the next step; False (nothing changes) at the last one."""
        i = self.index
        if i + 1 >= len(self.names):
            return False
        return self.go(self.names[i + 1])

    def previous(self, event=None):
        """Load the previous step; False (nothing changes) at the first one."""
        i = self.index
        if i == 0:
            return False
        return self.go(self.names[i - 1])

    def leave(self, event=None):
        """Leave the lessons: no focus, no window; the parameters stay as they are."""
        was = self.active or self.focus is not None
        self.param.update(active=False, focus=None, window=None)
        self._refresh()
        if was and self._on_focus is not None:
            self._on_focus(None)

    # -- internals -------------------------------------------------------------
    @param.depends("lesson", watch=True)
    def _lesson_changed(self):
        if not self._following:
            self._load()

    def _load(self):
        name = self.lesson
        if not self._following:
            self.state.apply_preset(name)
        self._show(name)

    def _show(self, name):
        focus = FIGURE_PRESETS[name]["focus"]
        self.param.update(active=True, focus=focus, window=focus_window(name),
                          generation=self.state.generation)
        self._refresh()
        if self._on_focus is not None:
            self._on_focus(focus)

    def _on_state_request(self, event):
        """The dashboard's own preset choice: follow a figure preset, leave on any other."""
        if not self.active or self.state.preset == self.lesson:
            return
        if self.state.preset in self.names:
            self._following = True
            try:
                self.lesson = self.state.preset
                self._load()
            finally:
                self._following = False
        else:
            self.leave()

    def _build(self, width, height):
        self._text = pn.pane.HTML("", width=width, height=height, margin=(4, 5),
                                  stylesheets=[_CSS], css_classes=["gc-lessons-text"])
        self._select = pn.widgets.Select.from_param(
            self.param.lesson, name="", width=width - 10, margin=(4, 5),
            options={_option(n): n for n in figure_names()})
        self._prev = pn.widgets.Button(label="◀ Previous", width=100, margin=(4, 5))
        self._next = pn.widgets.Button(label="Next ▶", width=100, margin=(4, 5))
        self._start = pn.widgets.Button(label="Start", color="primary", width=110,
                                        margin=(4, 5))
        self._leave = pn.widgets.Button(label="Leave lessons", width=width - 10, margin=(4, 5))
        self._prev.on_click(self.previous)
        self._next.on_click(self.next)
        self._start.on_click(self.start)
        self._leave.on_click(self.leave)
        self._layout = pn.Column(
            self._select, pn.Row(self._prev, self._start, self._next, width=width),
            self._text, self._leave, width=width + 10, css_classes=["gc-lessons"])

    def _refresh(self):
        i, n = self.index, len(self.names)
        text = lesson_text(self.lesson, i) if self.active else _intro_text(self.lesson, i)
        if self._text.object != text:
            self._text.object = text
        self._prev.disabled = not self.active or i == 0
        self._next.disabled = not self.active or i == n - 1
        self._start.label = "Load again" if self.active else "Start"
        # (no tooltip: it would open over the Next button beside it)
        self._leave.disabled = not self.active

    def __panel__(self):
        return self._layout
