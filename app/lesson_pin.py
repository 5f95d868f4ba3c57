"""A lesson's second run, pinned behind its own (the paper's grey curve)."""

from __future__ import annotations

import gearcore

__all__ = ["LessonPin"]


class LessonPin:
    """Pins the lesson's ``pin`` run once the lesson's run is shown, with that run's constant A
    (so that A_d and K_d1 compare), and unpins the run an earlier lesson pinned.

    Parameters
    ----------
    on_pin : callable or None
        ``on_pin(params, scenario)`` pins a run (GearboxParams), ``on_pin(None, None)``
        unpins it.
    """

    def __init__(self, on_pin):
        self._on_pin = on_pin
        self.pinned = None  # the params dict of the run the lesson pinned (or asked for)
        self.wanted = None  # (GearboxParams-changes, generation) to pin once shown

    def load(self, lesson, generation):
        """A lesson was loaded at the state's `generation`: pin its run when shown."""
        self.wanted = (lesson["pin"]["params"], generation) if lesson["pin"] else None
        if not lesson["pin"] and self.pinned is not None:
            self.pinned = None
            if self._on_pin is not None:
                self._on_pin(None, None)

    def change(self, state, lesson, changes):
        """Make a task's change on `state`, and pin the lesson's run again with it."""
        if lesson.get("pin"):  # set first: the run may be back before set_params returns
            self.wanted = (dict(lesson["pin"]["params"], **changes), state.generation + 1)
        if not state.set_params(**changes):
            self.wanted = None

    def shown(self, run):
        """`run` (or None) is shown: pin the run wanted, if it is the one it waits for."""
        if self.wanted is None or run is None:
            return
        changes, gen = self.wanted
        if run.generation >= gen:
            self.wanted = None
            A = run.meta.get("A")
            p = gearcore.GearboxParams.from_dict(run.params).copy(**changes)
            if "A" not in changes and A is not None:
                p = p.copy(A=float(A))
            self.pinned = p.to_dict()
            if self._on_pin is not None:
                self._on_pin(p, run.scenario)
