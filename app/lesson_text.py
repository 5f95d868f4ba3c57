"""The lessons' words on the page: a step's HTML, the plot it names, the zoom it asks for.

Plain functions of a lesson (a dict, see docs/lessons.md) and of the paper's figure
presets; no panel here.  `app.lessons_view` shows what they write.
"""

from __future__ import annotations

import html
import math

import gearcore
from gearcore.studies import lessons as L
from gearcore.model.figures import FIGURE_PRESETS
from gearcore.plotting.frames import PANELS

from .text import plain_html

__all__ = ["esc", "plot_name", "focus_window", "lesson_text", "intro_text", "option_label",
           "progress_html", "fmt_measure", "changes_text", "CSS", "SMALL_CSS"]

_PLOTS = {name: (sym, unit, meaning) for name, sym, unit, meaning in PANELS}
CSS = """
:host { overflow-y: auto; border: 1px solid #d8dde6; border-radius: 4px; }
.gc-lesson { font-size: 13px; line-height: 1.35; padding: 6px 8px; }
.gc-lesson p { margin: 0 0 6px 0; }
.gc-lesson-step { color: #1f4e9c; font-weight: 600; margin-bottom: 4px; }
.gc-lesson-look { border-left: 3px solid #e67e22; padding-left: 6px; }
.gc-lesson-note { color: #555; font-size: 12px; }
.gc-lesson-teacher { background: #fff7e0; border-left: 3px solid #c9a227; padding: 3px 6px; }
"""
SMALL_CSS = """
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


def option_label(lesson, length=60):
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


def intro_text(lessons, index):
    lesson = lessons[index]
    title = esc(lessons.title) if lessons.title else f"{len(lessons)} lessons"
    return ("<div class='gc-lesson'>"
            f"<div class='gc-lesson-step'>{title}</div>"
            f"<p>{len(lessons)} lessons. Each loads a set of parameters, says what the plots "
            "show and which plot to look at; some ask you to predict what a change will do, "
            "then measure it from the run.</p>"
            f"<p>Chosen: lesson {index + 1}, {esc(lesson['title'])}. "
            "Press <b>Start</b> to load it, or choose another.</p></div>")


def progress_html(lessons, done, index, active):
    """The progress line: a dot per lesson, filled when its task was revealed (ids in
    `done`), the current one (step `index`, counted from 0) ringed while `active`."""
    n = len(lessons)
    asks = [les["id"] for les in lessons if les["task"]]
    dots = "".join(
        f"<span class='{'d' if les['id'] in done else ('t' if les['task'] else 'n')}"
        f"{' c' if active and k == index else ''}' title='{esc(les['title'])}'></span>"
        for k, les in enumerate(lessons))
    where = f"Lesson {index + 1} of {n}" if active else f"{n} lessons"
    return (f"<div class='gc-small'><b>{where}</b> · tasks done: "
            f"{len([d for d in done if d in asks])} of {len(asks)}"
            f"<div class='gc-dots'>{dots}</div></div>")


def fmt_measure(spec, v):
    if v is None or not math.isfinite(v):
        return "not defined"
    if spec["kind"] == "disturbed_periods":
        return f"{v:.0f}"
    return f"{v:.3f}"



def changes_text(params):
    """'C_s = 0 N m s/rad, r = 1': a change in words, with units."""
    out = []
    for k, v in params.items():
        unit = gearcore.GearboxParams.unit(k)
        unit = f" {unit}" if unit and unit != "-" else ""
        val = f"{v:g}" if isinstance(v, (int, float)) and not isinstance(v, bool) else str(v)
        out.append(f"{k} = {val}{unit}")
    return ", ".join(out)
