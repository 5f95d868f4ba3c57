"""The pinned run: a second run kept beside the one shown, to compare with.

`PinMixin` is the part of `app.state.DashboardState` that holds the pinned reference
(`reference`, drawn in another colour behind the current run, compared in the
compare tab): the shown run pinned (`pin`), or parameters solved for it as this
session's job (`pin_params`: a link's pinned reference, a lesson's second curve).

A part of the state, not a whole: it pins the state's `run`, solves through the
state's runner and speaks through the state's message.
"""

from __future__ import annotations

import asyncio

import param

import gearcore

from .run import as_run
from .runner import JobCancelled

__all__ = ["PinMixin"]


class PinMixin(param.Parameterized):
    """The pinned reference of a `DashboardState` (see the module doc)."""

    reference = param.Parameter(default=None, doc="The pinned run shown in grey, or None.")

    def pin(self):
        """Keep the shown run as the grey reference."""
        if self.run is None:
            self._say("Nothing to pin yet.", "info")
            return False
        self.reference = self.run
        return True

    def clear_pin(self):
        self.reference = None

    def pin_params(self, p, scenario):
        """Solve `p` in `scenario` as this session's job and pin it (a link's pinned
        reference, a lesson's grey curve); a failure is said in a message."""
        return asyncio.ensure_future(self._pin_solved(p, scenario))

    async def _pin_solved(self, p, scenario):
        try:
            r = await self.runner.run_job(gearcore.simulate, p.to_dict(), scenario, lane="pin")
        except JobCancelled:
            return  # the page closed meanwhile: nobody to tell
        except Exception as exc:  # noqa: BLE001 - reported, the page goes on
            self._call_soon(self._say, "The link's pinned reference could not be solved: "
                            f"{exc}", "warning")
            return
        self._call_soon(setattr, self, "reference", as_run(0, scenario, r))
