"""A teacher's lessons file: the one the server names, and one uploaded on the page.

`configured_lessons` reads the file named by ``GEARCORE_LESSONS`` (else the
package's own lessons); `LessonFiles` is the teachers' card of the lessons pane,
whose upload hands a file that loads to ``on_lessons`` and names the mistakes of
one that does not (nothing changes then).
"""

from __future__ import annotations

import logging
import os

import panel as pn

from gearcore.studies import lessons as L

from .lesson_text import SMALL_CSS, esc
from .text import plain_html
from .uploads import ChunkedUpload

__all__ = ["LessonFiles", "configured_lessons", "LESSONS_ENV"]

log = logging.getLogger("gearcore.app")

#: The environment variable naming a teacher's lessons file the dashboard loads.
LESSONS_ENV = "GEARCORE_LESSONS"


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


class LessonFiles:
    """The teachers' card: upload a lessons file, see whether it was taken.

    Parameters
    ----------
    on_lessons : callable(gearcore.studies.lessons.Lessons)
        Takes the lessons of a file that loads.
    width : int
        Width of the card's text. [px]
    """

    def __init__(self, on_lessons, width):
        self._on_lessons = on_lessons
        self.upload = ChunkedUpload(on_file=self.on_file, on_too_large=self.too_large,
                                    max_bytes=L.MAX_LESSONS_FILE_BYTES, width=width - 10,
                                    css_classes=["gc-lessons-load"])
        self.file = pn.pane.HTML("", width=width, margin=(0, 5), stylesheets=[SMALL_CSS],
                                 css_classes=["gc-lessons-file"])
        self.card = pn.Card(
            pn.pane.HTML("<div class='gc-small'>A lessons file (YAML, see the project's "
                         "lessons guide) replaces these lessons on this page; check one first "
                         "with <code>gearcore lessons --check FILE</code>.</div>",
                         width=width, margin=(0, 5), stylesheets=[SMALL_CSS]),
            self.upload, self.file, title="Teachers: your own lessons", collapsed=True,
            width=width + 10, margin=(6, 0), css_classes=["gc-lessons-teachers"])

    def problem(self, text):
        """Say that the lessons file the server names could not be used."""
        self.file.object = f"<div class='gc-small gc-err'>{esc(text)}</div>"

    def on_file(self, name, data):
        shown = plain_html(name)
        try:
            lessons = L.load_text(data, name)
        except L.LessonsFileError as exc:
            items = "".join(f"<li>{esc(p)}</li>" for p in exc.problems[:12])
            more = (f"<li>… and {len(exc.problems) - 12} more</li>"
                    if len(exc.problems) > 12 else "")
            self.file.object = (f"<div class='gc-small gc-err'><b>{shown} was refused</b> "
                                f"({len(exc.problems)} mistake"
                                f"{'s' * (len(exc.problems) != 1)}); nothing was changed:"
                                f"<ul style='margin:2px 0 0 16px;padding:0'>{items}{more}"
                                "</ul></div>")
            return
        self._on_lessons(lessons)
        tasks = sum(1 for les in lessons if les["task"])
        self.file.object = (f"<div class='gc-small'><b>{shown}</b>: {len(lessons)} lessons, "
                            f"{tasks} with a task, loaded on this page.</div>")

    def too_large(self, name, nbytes):
        self.file.object = (f"<div class='gc-small gc-err'>{plain_html(name)} is over "
                            f"{L.MAX_LESSONS_FILE_BYTES} bytes; a lessons file may have at most "
                            f"{L.MAX_LESSONS_FILE_BYTES} bytes. Nothing was changed.</div>")
