"""The error function of a lesson's gear, drawn beside its text (small multiples when
the lesson varies a parameter, as Fig. 12's three r)."""

from __future__ import annotations

import numpy as np
import panel as pn
from bokeh.layouts import row
from bokeh.models import Range1d
from bokeh.plotting import figure

from gearcore.studies import lessons as L
from gearcore.plotting.frames import LINE_COLOR, REF_COLOR

__all__ = ["LessonDrawing"]


class LessonDrawing:
    """The lesson's drawing of E_r: `pane` (Bokeh) in `box`, hidden when nothing is drawn.

    Parameters
    ----------
    width : int
        Width of the drawing (shared by the small multiples). [px]
    """

    def __init__(self, width):
        self._width = width
        self.pane = pn.pane.Bokeh(None, margin=(2, 5))
        # (visibility on a box around it: the pane takes `visible` from the Bokeh object)
        self.box = pn.Column(self.pane, visible=False, margin=0,
                             css_classes=["gc-lesson-drawing"])

    def hide(self):
        self.box.visible = False

    def draw(self, lesson):
        """Draw the lesson's ``draw`` (hidden if it has none)."""
        spec = lesson.get("draw")
        if spec is None:
            self.box.visible = False
            return
        base = L.lesson_params(lesson)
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
        self.pane.object = row(*figs) if len(figs) > 1 else figs[0]
        self.box.visible = True
