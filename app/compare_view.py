"""The compare tab of a page: two chosen signals as z-scores on one plot, with their
Pearson r, and the difference current minus pinned (`gearcore.plotting.frames.compare_frame`).

It shares the five panels' window (`app.plots_view.PlotsView`), and is built when first
opened (most pages never open it).
"""

from __future__ import annotations

from functools import partial

import panel as pn

from gearcore.plotting.frames import COMPARE_NORMALISATION, PANELS, compare_frame
from gearcore.plotting.panels import CompareSet

from .diagnostics_view import held
from .plots_view import READOUT_CSS, READOUT_HEIGHT, fixed_height, pearson_text

__all__ = ["CompareView"]


class CompareView:
    """The compare tab's contents, in `slot` once `open()` has built them.

    Parameters
    ----------
    state : app.state.DashboardState
    plots_view : app.plots_view.PlotsView
        Whose window and window buttons the tab shares.
    is_open : callable
        True while the tab is shown (it is redrawn only then).
    on_view : callable
        Called when a choice the address holds changes.
    """

    def __init__(self, state, plots_view, doc, is_open, on_view):
        self.state, self.plots_view, self.doc = state, plots_view, doc
        self.is_open, self.on_view = is_open, on_view
        self.compare = None  # built when first opened
        self.slot = pn.Column(sizing_mode="stretch_width", margin=0)
        plots_view.drawn_listeners.append(self.update)

    def open(self):
        if self.compare is None:
            self._build()
        self.update()

    def view(self):
        """What the address holds of the tab (none before it was opened)."""
        if self.compare is None:
            return {}
        return {"cmp": f"{self.cmp_a.value},{self.cmp_b.value}", "diff": self.cmp_diff.value}

    def _win_copy(self, kind):
        """A second button for window choice `kind` (the tab has its own row)."""
        src = self.plots_view.win_buttons[kind]
        b = pn.widgets.Button(name=src.name, width=src.width, margin=(22, 2),
                              css_classes=[f"gc-cmp-win-{kind}"])
        b.on_click(partial(self.plots_view.show_window, kind))
        return b

    def _build(self):
        """The compare tab: two chosen signals as z-scores on one plot, and the difference
        current minus pinned; they share the five panels' window."""
        names = {f"{sym} [{unit}]": n for n, sym, unit, _ in PANELS}
        view = self.state.view
        cmp = (view.get("cmp") or "Kd,Da").split(",")
        pick = [c if c in names.values() else d for c, d in zip(cmp + ["", ""], ("Kd", "Da"))][:2]
        diff = view.get("diff") if view.get("diff") in names.values() else "Da"
        self.cmp_a = pn.widgets.Select(name="signal 1 (blue)", options=names, value=pick[0],
                                       css_classes=["gc-cmp-a"], width=170)
        self.cmp_b = pn.widgets.Select(name="signal 2 (red)", options=names, value=pick[1],
                                       css_classes=["gc-cmp-b"], width=170)
        self.cmp_diff = pn.widgets.Select(name="difference of", options=names, value=diff,
                                          css_classes=["gc-cmp-diff"], width=170)
        for w in (self.cmp_a, self.cmp_b, self.cmp_diff):
            w.param.watch(lambda e: (self.update(), self.on_view()), "value")
        self.cmp_readout = pn.pane.HTML("", css_classes=["gc-cmp-readout"], sizing_mode="stretch_width",
                                        margin=(2, 5),
                                        stylesheets=[READOUT_CSS, fixed_height(READOUT_HEIGHT)])
        self.compare = CompareSet(self.plots_view.plots.x_range)
        note = pn.pane.HTML(
            f"<small>Normalisation: {COMPARE_NORMALISATION}. The window is the one of the five "
            "panels (zoom here or there). The difference reads the pinned run at the current "
            "run's sample times (linear interpolation); A_d of both with the current run's A."
            "</small>", sizing_mode="stretch_width", margin=(0, 5),
            stylesheets=[READOUT_CSS, fixed_height(READOUT_HEIGHT)])
        self.slot.objects = [
            pn.FlexBox(self.cmp_a, self.cmp_b, self.cmp_diff, *[self._win_copy(k) for k in self.plots_view.win_buttons],
                       sizing_mode="stretch_width"),
            self.cmp_readout, note,
            pn.pane.Bokeh(self.compare.layout, sizing_mode="stretch_width", css_classes=["gc-compare"])]

    def update(self):
        """Redraw the compare tab from the shown run and window (only while it is open)."""
        if self.compare is None or not self.is_open():
            return
        s, run, window = self.state, self.state.run, self.plots_view.window
        if run is None or window is None:
            return
        ref = s.reference.as_mapping() if s.reference is not None else None
        cf = compare_frame(run.as_mapping(), s.x_unit, window, self.cmp_a.value,
                           self.cmp_b.value, ref, self.cmp_diff.value)
        with held(self.doc):
            self.compare.apply(cf, s.x_unit)
            self.cmp_readout.object = self._compare_html(cf)

    def _compare_html(self, cf):
        sym = {n: sy for n, sy, *_ in PANELS}
        a, b = sym[cf["a"]], sym[cf["b"]]
        w0, w1 = self.plots_view.window
        unit = "ms" if self.state.x_unit == "ms" else "T"
        ref = (f"pinned reference: <b>r = {pearson_text(cf['r_ref'])}</b>" if cf["has_ref"] else
               "no pinned reference (<i>Pin as reference</i> to compare)")
        return (f"<b>Pearson r</b>({a}, {b}) over {w0:.5g}&ndash;{w1:.5g} {unit}: current run "
                f"<b class='gc-cmp-r'>r = {pearson_text(cf['r'])}</b> · {ref} <small>({cf['samples']:,} "
                "samples) · r = +1: they rise and fall together; 0: no linear relation; "
                "&minus;1: one rises as the other falls</small>")
