"""The controls of a page, generated from the parameter declaration.

`param_widget` makes the widget of one parameter from `gearcore.GearboxParams`
(bounds, step, unit and doc become the slider or number box, its label and its
tooltip; C_s gets a log-like slider, `LogSlider`).  `Controls` lays them out in
the groups of `GROUPS` (the rest built when first opened), with the local-fault
card, the preset, scenario and time-axis choices; every change goes to the
session state (`app.state.DashboardState`) once, and the values in force come
back from it (`sync`).
"""

from __future__ import annotations

from functools import partial

import numpy as np
import panel as pn
import param

import gearcore
from gearcore import GearboxParams
from gearcore.model.motor import rated_speed_keeping_slip
from gearcore.model.params import FAULT_RANGES, parse_A

__all__ = ["Controls", "GROUPS", "OTHER", "FAULT_KINDS", "LogSlider", "param_widget",
           "label_of", "with_tip", "TitledFloatSlider", "TitledIntSlider"]

#: Control groups: title -> parameter names (faults and the motor speed have their own widgets).
GROUPS = {
    "Coupling": ["C_s"],
    "Error mode (a; e; r)": ["a_e", "e1_um", "r", "seed"],
    "Backlash": ["l_um"],
    "Tooth stiffness": ["C", "g", "a_k", "b_k", "c_k"],
    "Operation": ["n_sync_rpm", "load_factor", "mu"],
}
_IN_GROUPS = {n for names in GROUPS.values() for n in names} | {"faults"}
OTHER = [n for n in GearboxParams.names() if n not in _IN_GROUPS]

FAULT_KINDS = {"none": "none", "cracked (reduced stiffness)": "stiffness", "broken": "broken",
               "pitted": "pitting"}
#: Wait between a widget value arriving at the server and its watchers running. [ms]
SERVER_DEBOUNCE_MS = 0


def label_of(name):
    """Widget label: the model's name and its unit, e.g. 'C_s [N m s/rad]'."""
    unit = GearboxParams.unit(name) or "-"
    return f"{name} [{unit}]"


def param_widget(name, value, typed=False):
    """A widget for parameter `name` from its declaration (bounds, step, doc, unit).

    Sliders for linear ranges (throttled for the full run), number boxes for
    wide log ranges, counts with huge ranges, and for everything when `typed`.
    """
    par = GearboxParams.param[name]
    meta = par.metadata or {}
    doc = par.doc or ""
    label = label_of(name)
    common = {"sizing_mode": "stretch_width"}
    if name == "A":
        return pn.widgets.TextInput(name=f'{label} ("auto" or a number)', value=str(value),
                                    description=doc, **common)
    lo, hi = par.bounds
    inc = par.inclusive_bounds
    # Number boxes get no bounds in the browser: a browser-side bound keeps a typed value
    # in the box without sending it (no message, plots unchanged, the box snapping back
    # only on blur).  Every typed value reaches the server, which takes it or refuses it
    # with a message naming the range, and puts the value in force back into the box.
    if isinstance(par, param.Integer):
        if typed or hi - lo > 10_000:
            return pn.widgets.IntInput(name=f"{label} ({_range_text(lo, hi, inc)})", value=value,
                                       description=doc, **common)
        return TitledIntSlider(name=label, start=lo, end=hi, value=value, step=1, tooltip=doc,
                               **common)
    if name in LOG_SLIDERS and not typed:
        return LogSlider.make(name, value, label, doc)
    step = par.step or (hi - lo) / 1000
    if meta.get("log") or typed:
        return pn.widgets.FloatInput(name=f"{label} ({_range_text(lo, hi, inc)})", value=value,
                                     step=par.step or abs(value) * 0.1 or 1.0,
                                     description=doc, **common)
    start = lo if inc[0] else lo + step
    end = hi if inc[1] else hi - step
    digits = max(0, -int(np.floor(np.log10(step)))) if step < 1 else 0
    return TitledFloatSlider(name=label, start=start, end=end, step=step, value=value,
                             format=f"0.{'0' * digits}" if digits else "0", tooltip=doc, **common)


def _range_text(lo, hi, inc=(True, True)):
    """'0 to 2000', with '>' / '<' for an open end."""
    a = f"{lo:g}" if inc[0] else f"> {lo:g}"
    b = f"{hi:g}" if inc[1] else f"< {hi:g}"
    return f"{a} to {b}" if inc[0] and inc[1] else f"{a}, {b}"


#: Parameters whose slider runs on a log-like scale that still holds 0.
LOG_SLIDERS = ("C_s",)


class LogSlider:
    """A slider over u = log10(1 + v/v0) for a parameter from 0 up to decades above v0.

    0, 5, 50 and 500 (and every decade up to the declared bound) are a similar distance
    apart on the track.  A dragged value snaps to a 1-1.2-1.5-2-2.5-3-4-5-6-8 series of
    each decade, so the round values are easy to hit; the value shown is the value in
    force (`gc-w-NAME .bk-slider-value`).  The range is read from the parameter's
    declaration.
    """

    V0 = 1.0  # the scale's knee, in the parameter's unit
    NICE = (1.0, 1.2, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0)

    @classmethod
    def to_u(cls, v):
        return float(np.log10(1.0 + max(float(v), 0.0) / cls.V0))

    @classmethod
    def to_value(cls, u, lo, hi):
        v = cls.V0 * (10.0 ** float(u) - 1.0)
        if v <= 0.05 * cls.V0:
            v = 0.0
        else:
            k = np.floor(np.log10(v))
            grid = np.array(cls.NICE + (10.0,)) * 10.0 ** k
            v = float(grid[np.argmin(np.abs(grid - v))])
            v = float(f"{v:.6g}")
        return min(max(v, lo), hi)

    @classmethod
    def make(cls, name, value, label, doc):
        lo, hi = GearboxParams.param[name].bounds
        from bokeh.models import CustomJSTickFormatter

        # what the slider writes beside its title: the value of the position, as the server
        # snaps it (the server then puts the exact value in force back)
        fmt = CustomJSTickFormatter(args={"v0": cls.V0, "nice": list(cls.NICE), "lo": lo, "hi": hi},
                                    code="""
            let v = v0 * (Math.pow(10, tick) - 1)
            if (v <= 0.05 * v0) v = 0
            else {
              const k = Math.floor(Math.log10(v)), grid = nice.concat([10]).map(g => g * Math.pow(10, k))
              v = grid.reduce((a, b) => Math.abs(b - v) < Math.abs(a - v) ? b : a)
            }
            v = Math.min(Math.max(v, lo), hi)
            return Number(v.toPrecision(6)).toString()""")
        w = TitledFloatSlider(name=label, start=cls.to_u(lo), end=cls.to_u(hi), step=0.002,
                              value=cls.to_u(value), format=fmt, sizing_mode="stretch_width",
                              tooltip=f"{doc} (log-like scale: 0, 5, 50, 500 ... up to {hi:g})")
        w._gc_log = (lo, hi)
        return w

    @classmethod
    def shows(cls, widget, v):
        """True if the slider's position means the value `v`."""
        lo, hi = widget._gc_log
        return cls.to_value(widget.value, lo, hi) == v or abs(widget.value - cls.to_u(v)) < 1e-12


def _titled(base):
    """`base` with a `tooltip`: the browser's tooltip (a `title`) of the whole widget.

    Sliders have no `description` (the "?" icon) of their own; a row with a
    separate tooltip icon per slider doubles the page's elements, and every
    element makes each plot redraw slower.
    """

    class Titled(base):
        tooltip = param.String(default="", doc="Shown when the pointer rests on the widget.")

        _rename = {**base._rename, "tooltip": "html_attributes"}

        def _process_param_change(self, params):
            params = super()._process_param_change(params)
            if "html_attributes" in params:
                params["html_attributes"] = {"title": params["html_attributes"] or ""}
            return params

    Titled.__name__ = Titled.__qualname__ = f"Titled{base.__name__}"
    return Titled


TitledFloatSlider = _titled(pn.widgets.FloatSlider)
TitledIntSlider = _titled(pn.widgets.IntSlider)


def with_tip(widget, doc):
    """The widget with its doc as a tooltip."""
    if "description" in widget.param:
        if not widget.description:
            widget.description = doc
    elif "tooltip" in widget.param:
        widget.tooltip = doc
    return widget



class Controls:
    """The sidebar's controls of one session, bound to its `state`.

    A widget's change enters here once (`_apply`) and goes to the state; the state's
    values in force come back through `sync` (refused values snap back).  `extra` are
    more cards put below the parameter groups (the parameter files).
    """

    def __init__(self, state, extra=()):
        self.state = state
        self._syncing = False
        self._build(extra)
        state.param.watch(lambda e: self.sync(e.new), ["values"])
        state.param.watch(lambda *e: self.sync(state.values), ["scenario", "preset", "x_unit"])

    def _build(self, extra):
        s = self.state
        v = s.values
        self.widgets = {}
        self.preset = pn.widgets.Select(name="Preset (named parameter set)",
                                        options=list(gearcore.PRESETS), value=s.preset, css_classes=["gc-preset"],
                                        description="\n".join(f"{k}: {d}" for k, d in
                                                              gearcore.presets().items()),
                                        sizing_mode="stretch_width")
        self.preset.param.watch(lambda e: self._guard(s.apply_preset, e.new), "value")
        self.reset = pn.widgets.Button(name="Reset", button_type="default", css_classes=["gc-reset"],
                                       description="Back to the chosen preset's values.")
        self.reset.on_click(lambda e: s.reset())
        self.scenario = pn.widgets.RadioButtonGroup(
            name="Scenario", options={"steady": "steady", "full run (4 periods)": "full"},
            value=s.scenario, button_type="primary", button_style="outline", css_classes=["gc-scenario"],
            description=s.param.scenario.doc, sizing_mode="stretch_width")
        self.scenario.param.watch(lambda e: self._guard(setattr, s, "scenario", e.new), "value")
        self.x_unit = pn.widgets.RadioButtonGroup(
            name="Time axis", options={"time [ms]": "ms", "mesh periods [T]": "T"}, value=s.x_unit,
            css_classes=["gc-xunit"],
            button_style="outline", sizing_mode="stretch_width")
        self.x_unit.param.watch(lambda e: self._guard(setattr, s, "x_unit", e.new), "value")

        cards = []
        for title, names in GROUPS.items():
            ws = []
            for name in names:
                w = param_widget(name, v[name])
                if name == "n_sync_rpm":
                    # short enough for the sidebar (the rest is the tooltip)
                    w.name = "motor speed n_sync_rpm [rpm]"
                    doc = ("Synchronous speed of the motor. The rated speed n_rated_rpm "
                           "follows at the same rated slip, so the operating speed moves with it.")
                else:
                    doc = GearboxParams.param[name].doc
                self._bind(w, name)
                self.widgets[name] = w
                ws.append(with_tip(w, doc))
            cards.append(pn.Card(*ws, title=title, collapsed=False, sizing_mode="stretch_width",
                                 margin=(2, 0)))
        cards.insert(4, self._fault_card(v))
        # built when first opened: keeps the page light for everyone who never opens it
        self.other_card = pn.Card(title="Other parameters (geometry, inertias, motor, periods, "
                                  "sampling)", collapsed=True, sizing_mode="stretch_width",
                                  margin=(2, 0))
        self.other_card.param.watch(self._build_other, "collapsed")
        cards.append(self.other_card)

        self.column = pn.Column(
            pn.Row(self.preset, pn.Column(pn.Spacer(height=18), self.reset, width=90),
                   sizing_mode="stretch_width"),
            pn.pane.Markdown("**Scenario**", margin=(0, 5)), self.scenario,
            pn.pane.Markdown("**Time axis**", margin=(0, 5)), self.x_unit,
            *cards, *extra, sizing_mode="stretch_width")

    def _build_other(self, event=None):
        if self.other_card.collapsed or len(self.other_card.objects):
            return
        v = self.state.values
        rows = []
        for name in OTHER:
            w = param_widget(name, v[name], typed=True)
            self._bind(w, name)
            self.widgets[name] = w
            rows.append(with_tip(w, GearboxParams.param[name].doc))
        self.other_card.objects = rows

    def _fault_card(self, v):
        z1 = v["z1"]
        self.f_kind = pn.widgets.Select(name="fault kind", options=FAULT_KINDS, value="none",
                                        description="A local fault of one pinion tooth (MODEL.md 8).",
                                        sizing_mode="stretch_width")

        def slider(cls, name, lo, hi, step, value):
            return cls(name=name, start=lo, end=hi, step=step, value=value,
                       sizing_mode="stretch_width")

        self.f_tooth = slider(TitledIntSlider, "tooth [-] (pinion tooth number)",
                              0, z1 - 1, 1, 3)
        self.f_factor = slider(TitledFloatSlider,
                               "stiffness factor [-] (share of C left)", *FAULT_RANGES["factor"], 0.005, 0.25)
        self.f_depth = slider(TitledFloatSlider, "pit depth depth_um [um]",
                              *FAULT_RANGES["depth_um"], 1.0, 20.0)
        self.f_start = slider(TitledFloatSlider, "pit start [-] (fraction of T)",
                              *FAULT_RANGES["start"], 0.01, 0.3)
        self.f_end = slider(TitledFloatSlider, "pit end [-] (fraction of T)",
                            *FAULT_RANGES["end"], 0.01, 0.6)
        self._fault_docs = {
            self.f_tooth.name: "Which pinion tooth is faulty (0 .. z1-1); the hover shows the "
                               "tooth in mesh.",
            self.f_factor.name: "Cracked tooth: its stiffness is multiplied by this factor "
                                "(the paper's Figs. 13-15 use 0.68, 0.25 and 0.075).",
            self.f_depth.name: "Pitting: depth of the pit, added to the tooth error.",
            self.f_start.name: "Pitting: where the pit starts in the tooth's mesh period.",
            self.f_end.name: "Pitting: where the pit ends in the tooth's mesh period.",
        }
        self.f_note = pn.pane.Markdown("", visible=False, margin=(0, 5))
        for w in (self.f_kind, self.f_tooth, self.f_factor, self.f_depth, self.f_start, self.f_end):
            if isinstance(w, pn.widgets.Select):
                w.param.watch(lambda e: self._fault_changed(), "value")
            else:
                w.param.watch(partial(self._live, self._fault_changed_value), "value")
                w.param.watch(partial(self._final, self._fault_changed_value), "value_throttled")
        for w, key in ((self.f_kind, "kind"), (self.f_tooth, "tooth"), (self.f_factor, "factor"),
                       (self.f_depth, "depth"), (self.f_start, "start"), (self.f_end, "end")):
            w.css_classes = [f"gc-fault-{key}"]
        self._fault_rows = [(w, with_tip(w, self._fault_docs[w.name])) for w in
                            (self.f_tooth, self.f_factor, self.f_depth, self.f_start, self.f_end)]
        self._fault_visibility()
        return pn.Card(self.f_kind, *[row for _, row in self._fault_rows], self.f_note,
                       title="Local fault", collapsed=False, sizing_mode="stretch_width",
                       margin=(2, 0))

    def _fault_visibility(self):
        k = self.f_kind.value
        show = {self.f_tooth: k != "none", self.f_factor: k == "stiffness",
                self.f_depth: k == "pitting", self.f_start: k == "pitting", self.f_end: k == "pitting"}
        for w, row in self._fault_rows:
            vis = show[w]
            for obj in (w, row):
                if obj.visible != vis:
                    obj.visible = vis

    def _faults_from_widgets(self):
        k = self.f_kind.value
        if k == "none":
            return []
        f = {"kind": k, "tooth": int(self.f_tooth.value)}
        if k == "stiffness":
            f["factor"] = float(self.f_factor.value)
        elif k == "pitting":
            f.update(depth_um=float(self.f_depth.value), start=float(self.f_start.value),
                     end=float(self.f_end.value))
        return [f]

    def _fault_changed_value(self, _value):
        self._fault_changed()

    def _fault_changed(self):
        if self._syncing:
            return
        self._fault_visibility()
        if not self.state.set_params(faults=self._faults_from_widgets()):
            self.sync(self.state.values)

    def _guard(self, fn, *args):
        if not self._syncing:
            fn(*args)

    def _bind(self, w, name):
        w.css_classes = [*w.css_classes, f"gc-w-{name}"]
        # Panel waits SERVER_DEBOUNCE_MS (50 ms by default) after a value arrives before
        # telling the watchers; the session runner already coalesces requests, so the
        # wait is only latency.
        w._debounce = SERVER_DEBOUNCE_MS
        apply = partial(self._apply, name, w)
        if isinstance(w, pn.widgets.TextInput):
            w.param.watch(lambda e: self._guard(apply, e.new), "value")
        elif "value_throttled" in w.param:
            w.param.watch(partial(self._live, apply), "value")
            w.param.watch(partial(self._final, apply), "value_throttled")
        else:
            w.param.watch(lambda e: self._guard(apply, e.new), "value")

    def _live(self, apply, event):
        """Live slider value: followed in the steady view; the full run waits for release."""
        if self._syncing or self.state.scenario != "steady":
            return
        apply(event.new)

    def _final(self, apply, event):
        if self._syncing or event.new is None:
            return
        apply(event.new)

    def _apply(self, name, widget, value):
        s = self.state
        if name == "A":
            text = str(value).strip()
            try:
                value = parse_A(text)
            except ValueError:
                s._say(f'Parameter \'A\' must be "auto" or a number, not {text!r}.', "warning")
                self.sync(s.values)
                return
        if getattr(widget, "_gc_log", None) is not None:
            value = LogSlider.to_value(value, *widget._gc_log)
        if name == "n_sync_rpm":
            n_rated = rated_speed_keeping_slip(float(value), s.values["n_sync_rpm"], s.values["n_rated_rpm"])
            ok = s.set_params(n_sync_rpm=value, n_rated_rpm=round(n_rated, 9))
        else:
            ok = s.set_params(**{name: value})
        if not ok:
            self.sync(s.values)

    def sync(self, values):
        """Show `values` in the widgets without triggering requests."""
        self._syncing = True
        try:
            for name, w in self.widgets.items():
                v = values[name]
                if name == "A":
                    v = str(v)
                if getattr(w, "_gc_log", None) is not None:
                    if not LogSlider.shows(w, v):
                        w.value = LogSlider.to_u(v)
                elif w.value != v:
                    w.value = v
            z1 = values["z1"]
            if self.f_tooth.end != z1 - 1:
                self.f_tooth.param.update(end=z1 - 1, value=min(self.f_tooth.value, z1 - 1))
            faults = values["faults"]
            if faults:
                f = faults[0]
                self.f_kind.value = f["kind"]
                self.f_tooth.value = int(f["tooth"])
                if f["kind"] == "stiffness":
                    self.f_factor.value = float(f["factor"])
                elif f["kind"] == "pitting":
                    self.f_depth.value = float(f["depth_um"])
                    self.f_start.value = float(f["start"])
                    self.f_end.value = float(f["end"])
            elif self.f_kind.value != "none":
                self.f_kind.value = "none"
            self._fault_visibility()
            more = len(faults) - 1
            self.f_note.object = (f"{len(faults)} faults are set (from a file or link); the controls "
                                  "show the first, and changing them keeps only that one."
                                  if more > 0 else "")
            self.f_note.visible = more > 0
            if self.preset.value != self.state.preset:
                self.preset.value = self.state.preset
            if self.scenario.value != self.state.scenario:
                self.scenario.value = self.state.scenario
            if self.x_unit.value != self.state.x_unit:
                self.x_unit.value = self.state.x_unit
        finally:
            self._syncing = False

