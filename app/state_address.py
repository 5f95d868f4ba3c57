"""The session's address: the state written as a link, and a link applied to the state.

`AddressMixin` is the part of `app.state.DashboardState` that the page's address
deals with: `query` writes the session as query text, `apply_query` applies a link's
arguments (bad values reported and left at their defaults), and `view` holds what the
address keeps besides the parameters (`VIEW_KEYS`), changed with `set_view`.  The
text itself is read and written by `app.link` (plain functions); this part applies it.

A part of the state, not a whole: it works on the state's parameters, scenario, time
unit, preset and pinned reference, and ends with the state's request.
"""

from __future__ import annotations

import param

import gearcore

from .link import VIEW_KEYS, link_query, read_link, read_reference

__all__ = ["AddressMixin"]


class AddressMixin(param.Parameterized):
    """The address of a `DashboardState` (see the module doc)."""

    view = param.Dict(default={}, doc="What the page's address holds besides the parameters "
                                      "(VIEW_KEYS: the zoom window, the open tab, the lesson "
                                      "step, the compare choices, the clipped panels), as text.")

    #: (GearboxParams, scenario) of the pinned reference the last link asked for, or None
    link_reference = None

    def query(self):
        """URL query text of the session (`app.link.link_query`)."""
        return link_query(self._p.to_dict(), self.scenario, self.x_unit, self.preset,
                          self.reference, self.view)

    def apply_query(self, args, request=True):
        """Apply URL arguments (name -> text); bad ones are reported and left at the defaults.

        Returns the list of messages (also shown as one message).  Ends with
        exactly one request (none if `request` is False).
        """
        link = read_link(args, self.scenario)
        if link.preset is not None:
            self._set_quietly(preset=link.preset)
        if link.x_unit is not None:
            self.x_unit = link.x_unit
        problems, p, scenario, view = link.problems, link.params, link.scenario, link.view
        self.link_reference = None
        too_many = self.limit_message(p, scenario)
        if too_many:
            problems.append(f"The link's run was not used: {too_many} The defaults are shown.")
            p, scenario = gearcore.preset("default"), "steady"
        if link.ref_args:
            self.link_reference = read_reference(link.ref_args, problems, self.limit_message)
        self._p = p
        self._set_quietly(scenario=scenario)
        self.view = view
        if problems:
            self._say(" ".join(problems), "warning")
        self.values = self._p.to_dict()
        if request:
            self.request()
        return problems

    def set_view(self, **items):
        """Change what the address holds of the view (VIEW_KEYS; '' or None removes one)."""
        view = dict(self.view)
        for k, v in items.items():
            if k not in VIEW_KEYS:
                raise ValueError(f"set_view: {k!r} is not a view key; allowed: {', '.join(VIEW_KEYS)}.")
            if v in ("", None):
                view.pop(k, None)
            else:
                view[k] = str(v)
        if view != self.view:
            self.view = view
