"""A lesson's task, one round: the student predicts, the change is made, the reveal measures.

`LessonRound` keeps the round's progress (``task``: its phase, the choice, the
numbers measured before and after the change) and the widgets that ask and
answer.  It reads the runs shown from the dashboard's state and the lesson from
the lessons view that owns it; loading lessons, making a button's change and
counting the lessons done stay with that view.
"""

from __future__ import annotations

import math

import panel as pn

from gearcore.studies import lessons as L

from .lesson_text import SMALL_CSS, changes_text, esc, fmt_measure

__all__ = ["LessonRound", "same_gear"]


def same_gear(a, b, loose=(), rel=0.02):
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


class LessonRound:
    """The predict-change-reveal round of the current lesson's task.

    Parameters
    ----------
    view : app.lessons_view.LessonsView
        The lessons view: its ``state``, ``current`` lesson, ``active`` and
        ``generation`` (the state's generation when the step was loaded).
    on_change : callable()
        Called when the student's prediction changes (the view redraws).
    width : int
        Width of the task's box. [px]
    """

    def __init__(self, view, on_change, width):
        self._view = view
        self._on_change = on_change
        self.task = None  # the round's progress: see reset
        self.question = pn.pane.HTML("", width=width, margin=(4, 5), stylesheets=[SMALL_CSS],
                                     css_classes=["gc-lesson-task"])
        self.predict_box = pn.widgets.RadioBoxGroup(options=[], value=None, inline=False,
                                                    width=width - 10, margin=(0, 10),
                                                    css_classes=["gc-lesson-predict"])
        self.predict_box.param.watch(self._on_predict, "value")
        self.apply = pn.widgets.Button(label="Apply the change", color="primary",
                                       width=width - 10, margin=(4, 5),
                                       css_classes=["gc-lesson-apply"])
        self.reveal = pn.widgets.Button(label="Reveal: measure the run", color="success",
                                        width=width - 10, margin=(4, 5),
                                        css_classes=["gc-lesson-reveal"])
        self.answer = pn.pane.HTML("", width=width, margin=(4, 5), stylesheets=[SMALL_CSS],
                                   css_classes=["gc-lesson-answer"])
        self.box = pn.Column(self.question, self.predict_box, self.apply, self.reveal,
                             self.answer, visible=False, width=width + 10,
                             css_classes=["gc-lesson-taskbox"])

    # -- the round's steps -------------------------------------------------------
    def reset(self):
        """A new round for the current lesson (none if it has no task or none is loaded)."""
        view = self._view
        task = view.current.get("task") if view.active else None
        self.task = None if task is None else {"phase": "ask", "choice": None}
        self.predict_box.value = None

    def predict(self, key):
        """Choose the prediction `key` (a choice's key: 'higher', 'lower', 'same' or the
        range's number as text)."""
        labels = {c["key"]: c["label"] for c in self._choices()}
        self.predict_box.value = labels[key]

    def lock(self):
        """Lock the prediction and measure the run before the change; False if the round
        is not there yet."""
        t, state = self.task, self._view.state
        if t is None or t["phase"] != "predicted" or not self.ready_before():
            return False
        task = self._view.current["task"]
        t["before"] = L.measure(task["measure"], state.run.as_result(), self._ref_result())
        t["before_params"] = dict(state.run.params)
        t["phase"] = "changing"
        return True

    def measure(self):
        """Measure the run shown and judge the prediction; False if it cannot be yet."""
        t = self.task
        if t is None or not self.ready_after():
            return False
        task = self._view.current["task"]
        after = L.measure(task["measure"], self._view.state.run.as_result(), self._ref_result())
        held, outcome = L.judge(task["predict"], t["choice"], after, t.get("before"))
        t.update(after=after, held=held, outcome=outcome, phase="revealed")
        return True

    @property
    def revealed(self):
        """The reveal: dict(before, after, held, outcome, choice) or None."""
        t = self.task
        if t is None or t["phase"] != "revealed":
            return None
        return {k: t.get(k) for k in ("before", "after", "held", "outcome", "choice")}

    def _choices(self):
        task = self._view.current.get("task") or {}
        return (task.get("predict") or {}).get("choices", [])

    def _on_predict(self, event):
        t = self.task
        if t is None or t["phase"] not in ("ask", "predicted"):
            return
        keys = {c["label"]: c["key"] for c in self._choices()}
        t["choice"] = keys.get(event.new)
        t["phase"] = "predicted" if t["choice"] is not None else "ask"
        self._on_change()

    # -- is the run the round needs shown? ----------------------------------------
    def _target_params(self):
        """The parameters of the run the reveal reads: after the change, else the lesson's."""
        lesson = self._view.current
        p = L.lesson_params(lesson)
        change = (lesson["task"] or {}).get("change")
        if change:
            p = p.copy(**change["params"])
        return p

    def _shown(self, target, loose=()):
        view = self._view
        run = view.state.run
        return (run is not None and run.generation >= view.generation
                and run.scenario == view.current["scenario"]
                and same_gear(run.params, target.to_dict(), loose))

    def _ref_ok(self, target):
        """The pinned run belongs to `target` (or the measure needs none)."""
        lesson, state = self._view.current, self._view.state
        if lesson["task"]["measure"]["kind"] != "disturbed_periods":
            return True
        ref, run = state.reference, state.run
        if ref is None or run is None:
            return False
        want = target.copy(**lesson["pin"]["params"]).to_dict()
        want["A"] = ref.params.get("A")
        return same_gear(ref.params, want)

    def _ref_result(self):
        ref = self._view.state.reference
        return ref.as_result() if ref is not None else None

    def ready_before(self):
        p = L.lesson_params(self._view.current)
        return self._shown(p) and self._ref_ok(p)

    def ready_after(self):
        t = self.task
        task = self._view.current["task"]
        if task.get("change"):
            if t["phase"] != "changing":
                return False
            loose = tuple(task["change"]["params"]) if task["change"]["by"] == "student" else ()
            target = self._target_params()
            return self._shown(target, loose) and self._ref_ok(target)
        return t["phase"] == "predicted" and self.ready_before()

    # -- the widgets ---------------------------------------------------------------
    def refresh(self):
        t = self.task
        self.box.visible = t is not None
        if t is None:
            return
        task = self._view.current["task"]
        if task is None:
            self.task = None
            self.box.visible = False
            return
        change = task.get("change")
        labels = [c["label"] for c in self._choices()]
        if list(self.predict_box.options) != labels:
            self.predict_box.options = labels
        self.predict_box.disabled = t["phase"] not in ("ask", "predicted")
        what = L.measure_label(task["measure"])
        q = [f"<p><b>Predict:</b> {esc(task['question'])}</p>",
             f"<p class='gc-lesson-note'>Measured from the run: {esc(what)}.</p>"]
        self.question.object = "<div class='gc-small'>" + "".join(q) + "</div>"
        # the change
        self.apply.visible = change is not None and t["phase"] in ("ask", "predicted")
        if change is not None:
            self.apply.label = ("Apply the change: " + changes_text(change["params"])
                                if change["by"] == "button"
                                else "My prediction is made: I will make the change")
            self.apply.disabled = t["phase"] != "predicted" or not self.ready_before()
        ready = t["phase"] != "revealed" and self.ready_after()
        self.reveal.visible = t["phase"] != "revealed"
        self.reveal.disabled = not ready
        self.answer.object = self._answer_html(t, task, change, ready)

    def _answer_html(self, t, task, change, ready):
        if t["phase"] == "ask":
            return "<div class='gc-small'><i>Choose your prediction first.</i></div>"
        if t["phase"] == "predicted" and not self.ready_before():
            return "<div class='gc-small'><i>Waiting for the lesson's run…</i></div>"
        if t["phase"] == "changing" and not ready:
            if change["by"] == "student":
                extra = f" {esc(change['text'])}" if change["text"] else ""
                return (f"<div class='gc-small'><b>Now make the change:</b> "
                        f"{esc(changes_text(change['params']))}.{extra} The reveal opens when "
                        "its run is shown.</div>")
            return "<div class='gc-small'><i>Solving the changed run…</i></div>"
        if t["phase"] != "revealed":
            return ""
        spec = task["measure"]
        what = L.measure_label(spec)
        label = {c["key"]: c["label"] for c in self._choices()}
        parts = []
        if t.get("before") is not None:
            parts.append(f"{esc(what)}: <b>{fmt_measure(spec, t['before'])}</b> before the "
                         f"change, <b class='gc-lesson-after'>{fmt_measure(spec, t['after'])}"
                         f"</b> after it ({esc(changes_text(change['params']))}).")
        else:
            parts.append(f"{esc(what)}: <b class='gc-lesson-after'>"
                         f"{fmt_measure(spec, t['after'])}</b>.")
        outcome = label.get(t["outcome"], "none of the choices")
        verdict = ("<span class='gc-held'>Your prediction held.</span>" if t["held"] else
                   "<span class='gc-missed'>Your prediction did not hold.</span>")
        parts.append(f"You predicted “{esc(label.get(t['choice'], ''))}”; the run says "
                     f"“{esc(outcome)}”. {verdict}")
        if task["explain"]:
            parts.append(esc(task["explain"]))
        return "<div class='gc-small gc-lesson-reveal-text'>" + "".join(
            f"<p>{p}</p>" for p in parts) + "</div>"
