"""Session state of the dashboard: parameters, scenario, the shown and pinned runs.

A plain `param.Parameterized` (no panel import), so it can be tested without a
browser.  Data flows one way: a widget calls a method here, which validates the
change with `gearcore.GearboxParams` and hands one request to `submit` (the
session's `app.runner.SessionRunner`); the runner calls `accept` / `fail` when
the answer comes back, and the views watch `run`, `busy`, `progress` and
`message`.

Generations
-----------
Every request gets the next number of `generation`.  A result is drawn only if

- its generation is newer than the one shown (`shown_generation`): a run
  never replaces a newer one;
- it answers the scenario chosen now (a steady run that comes back after the
  user chose the full run, or the other way round, is dropped);
- for the full run, it answers the newest request: a superseded full run is
  cancelled in the worker and its result, if any, is dropped.

While a slider is dragged in the steady view the newest request is usually
still pending when the one in flight comes back; that result is drawn (it is
newer than what is shown), so the view follows the slider with at most one
solve of lag, and the newest value is always solved last.
"""

from __future__ import annotations

import copy
import json
import math
from dataclasses import dataclass, field
from urllib.parse import parse_qsl, urlencode

import param

import gearcore
from gearcore import GearboxParams
from gearcore.params import MAX_PARAMS_FILE_BYTES, _short

__all__ = ["DashboardState", "Request", "Run", "regime", "RESONANCE_BAND", "SCENARIOS",
           "MAX_SAMPLES", "expected_samples", "VIEW_KEYS", "REF_PREFIX", "params_query"]

SCENARIOS = ("steady", "full")
#: Keys of the address that hold the view (set by the page, checked by it when a link is
#: opened): zoom window "lo,hi" in the time unit, open tab, lesson step, compare choices,
#: the panels clipped to their 1st-99th percentile, the lessons whose task was revealed.
VIEW_KEYS = ("win", "tab", "lesson", "cmp", "diff", "clip", "done")
#: Prefix of the pinned reference's parameters (and scenario) in the address.
REF_PREFIX = "ref."
#: Resonance ratio N = f_mesh/f_n counted as "at resonance" (inclusive).
RESONANCE_BAND = (0.8, 1.2)
#: Largest run the dashboard asks for (samples); beyond it the request is refused.
MAX_SAMPLES = 3_000_000


def regime(N):
    """"under", "at" or "over" resonance for the resonance ratio N (see RESONANCE_BAND)."""
    lo, hi = RESONANCE_BAND
    if N < lo:
        return "under"
    if N <= hi:
        return "at"
    return "over"


def expected_samples(p, scenario):
    """Samples a run of `scenario` would record, from the nominal mesh period (MODEL.md 11)."""
    if scenario == "steady":
        return p.show_mesh * p.samples_per_mesh
    # nominal T from the synchronous speed: a slight overestimate of the samples
    T = 2 * math.pi / (2 * math.pi * p.n_sync_rpm / 60 * p.z1)
    return int((p.t_runup + p.t_free + p.t_ramp + p.t_const) / T * p.samples_per_mesh) + 1


@dataclass
class Request:
    """One solve asked for by a session."""

    generation: int
    params: dict
    scenario: str


@dataclass
class Run:
    """A finished run: the worker's answer plus the generation that asked for it."""

    generation: int
    scenario: str
    signals: dict
    meta: dict
    params: dict = field(default_factory=dict)

    def as_mapping(self):
        return {"signals": self.signals, "meta": self.meta, "params": self.params}


class DashboardState(param.Parameterized):
    """What one browser session sees and asks for.

    Parameters
    ----------
    submit : callable, optional
        ``submit(Request)``; called once per accepted change.  Without it the
        state records requests in `requests` (handy in tests).
    """

    scenario = param.Selector(default="steady", objects=list(SCENARIOS),
                              doc="steady: settled operation at the operating point; full: the "
                                  "four operating periods from rest.")
    x_unit = param.Selector(default="ms", objects=["ms", "T"], doc="Time axis in ms or in mesh periods T.")
    preset = param.Selector(default="default", objects=["default"], doc="Named parameter set.")
    values = param.Dict(default={}, doc="The current parameters (GearboxParams.to_dict()).")
    run = param.Parameter(default=None, doc="The run shown (Run) or None.")
    reference = param.Parameter(default=None, doc="The pinned run shown in grey, or None.")
    generation = param.Integer(default=0, doc="Number of the newest request.")
    shown_generation = param.Integer(default=0, doc="Number of the request whose run is shown.")
    busy = param.Boolean(default=False, doc="A request is not answered yet.")
    progress = param.Number(default=0.0, bounds=(0.0, 1.0), doc="Progress of the running full run.")
    message = param.String(default="", doc="A plain message for the user ('' for none).")
    message_kind = param.Selector(default="info", objects=["info", "warning", "danger"])
    view = param.Dict(default={}, doc="What the page's address holds besides the parameters "
                                      "(VIEW_KEYS: the zoom window, the open tab, the lesson "
                                      "step, the compare choices, the clipped panels), as text.")

    def __init__(self, submit=None, **params):
        super().__init__(**params)
        self.param.preset.objects = list(gearcore.PRESETS)
        self._submit = submit
        self.requests = []
        self._p = gearcore.preset(self.preset)
        self._done = 0  # newest generation answered (result or failure)
        self._hold = False
        self.link_reference = None  # (GearboxParams, scenario) of a link's pinned reference
        self.values = self._p.to_dict()

    # -- parameters -------------------------------------------------------
    @property
    def params(self):
        """A copy of the current parameters (GearboxParams)."""
        return self._p.copy()

    def set_params(self, **changes):
        """Change parameters together; one request if valid, else a message and no change.

        Returns True if the change was accepted.
        """
        changes = {k: v for k, v in changes.items() if self.values.get(k, object()) != v}
        if not changes:
            return True
        try:
            p = self._p.copy(**copy.deepcopy(changes))
        except ValueError as exc:
            self._refuse(str(exc))
            return False
        too_many = self.limit_message(p, self.scenario)
        if too_many:
            self._refuse(too_many)
            return False
        self._p = p
        self._after_change()
        return True

    def _refuse(self, text):
        """A refused change: the message at once, and every view shown the values in force.

        `values` is set again (a new dict, equal to the old): its watchers put the values
        in force back into every control and the address, whatever the control shows now.
        """
        self._say(text, "warning")
        self.param.trigger("values")

    @staticmethod
    def limit_message(p, scenario):
        """The message refusing a run of `p` and `scenario` over MAX_SAMPLES ('' if under)."""
        n = expected_samples(p, scenario)
        if n <= MAX_SAMPLES:
            return ""
        return (f"This {scenario} run would record about {n:,} samples; the dashboard draws at "
                f"most {MAX_SAMPLES:,}. Lower samples_per_mesh, show_mesh or the period "
                "durations. The values in force are kept.")

    def replace_params(self, p, scenario=None, why=""):
        """Replace every parameter (preset, reset, file); one request.

        Refused (a message, nothing changes; returns False) if the run would be over
        MAX_SAMPLES.
        """
        too_many = self.limit_message(p, scenario or self.scenario)
        if too_many:
            self._refuse(too_many)
            return False
        self._p = p.copy()
        self._hold = True
        try:
            if scenario is not None:
                self.scenario = scenario
        finally:
            self._hold = False
        if why:
            self._say(why, "info")
        self._after_change()
        return True

    def _after_change(self):
        self.values = self._p.to_dict()
        self._clear_message_if("warning")
        self.request()

    def apply_preset(self, name):
        """Load a named set (and its scenario)."""
        if name not in gearcore.PRESETS:
            self._say(f"Unknown preset '{name}'; allowed: {', '.join(gearcore.PRESETS)}.", "warning")
            return False
        old = self.preset
        self._hold = True
        try:
            self.preset = name
        finally:
            self._hold = False
        if self.replace_params(gearcore.preset(name), gearcore.PRESETS[name].get("scenario", "steady")):
            return True
        self._hold = True
        try:
            self.preset = old
        finally:
            self._hold = False
        return False

    def reset(self):
        """Back to the chosen preset's values."""
        self.replace_params(gearcore.preset(self.preset), why="")
        self._clear_message_if("warning", "danger", "info")

    def load_json(self, data, filename="parameters"):
        """Load parameters from the bytes of a JSON file; a bad file changes nothing."""
        if data is None:
            return False
        if len(data) > MAX_PARAMS_FILE_BYTES:
            self._say(f"'{filename}' is {len(data)} bytes; a parameter file may have at most "
                      f"{MAX_PARAMS_FILE_BYTES} bytes. Nothing was changed.", "warning")
            return False
        try:
            text = data.decode("utf-8") if isinstance(data, bytes) else str(data)
        except UnicodeDecodeError:
            self._say(f"'{filename}' is not a text file. Nothing was changed.", "warning")
            return False
        if not text.lstrip().startswith("{"):
            self._say(f"'{filename}' is not a JSON object of parameters. Nothing was changed.",
                      "warning")
            return False
        try:
            p = GearboxParams.from_json(text)
        except ValueError as exc:
            self._say(f"'{filename}' was not loaded: {exc} Nothing was changed.", "warning")
            return False
        return self.replace_params(p, why=f"Loaded the parameters of '{filename}'.")

    def params_json(self):
        """The current parameters as JSON text (what `gearcore simulate --params` reads)."""
        return self._p.to_json() + "\n"

    # -- URL ----------------------------------------------------------------
    def query(self):
        """URL query text holding every value that differs from the defaults, the preset
        chosen, the pinned reference's parameters (``ref.`` names) and the view (VIEW_KEYS)."""
        q = params_query(self._p.to_dict())
        if self.scenario != "steady":
            q["scenario"] = self.scenario
        if self.x_unit != "ms":
            q["x"] = self.x_unit
        if self.preset != "default":
            q["preset"] = self.preset
        if self.reference is not None:
            ref = params_query(self.reference.params)
            q.update({REF_PREFIX + k: v for k, v in ref.items()})
            q[REF_PREFIX + "scenario"] = self.reference.scenario
        q.update({k: str(v) for k, v in self.view.items() if k in VIEW_KEYS and v not in ("", None)})
        return urlencode(q)

    def apply_query(self, args, request=True):
        """Apply URL arguments (name -> text); bad ones are reported and left at the defaults.

        Returns the list of messages (also shown as one message).  Ends with
        exactly one request (none if `request` is False).
        """
        if isinstance(args, str):
            args = dict(parse_qsl(args.lstrip("?"), keep_blank_values=True))
        problems = []
        p = gearcore.preset("default")
        scenario = self.scenario
        ref_args, view = {}, {}
        self.link_reference = None
        for key, text in args.items():
            if isinstance(text, list):
                text = text[-1] if text else ""
            if isinstance(text, bytes):
                text = text.decode("utf-8", "replace")
            if key.startswith(REF_PREFIX):
                ref_args[key[len(REF_PREFIX):]] = text
                continue
            if key in VIEW_KEYS:
                view[key] = text[:200]  # checked by the page when it applies them
                continue
            if key == "preset":
                if text in gearcore.PRESETS:
                    self._hold = True
                    try:
                        self.preset = text
                    finally:
                        self._hold = False
                else:
                    problems.append(f"preset={_short(text)} is not known; it was ignored.")
                continue
            if key == "scenario":
                if text in SCENARIOS:
                    scenario = text
                else:
                    problems.append(f"scenario={_short(text)} is not known (allowed: steady, full).")
                continue
            if key == "x":
                if text in ("ms", "T"):
                    self.x_unit = text
                else:
                    problems.append(f"x={_short(text)} is not known (allowed: ms, T).")
                continue
            if key not in GearboxParams.names():
                problems.append(f"{_short(key)} is not a parameter; it was ignored.")
                continue
            try:
                value = _parse_value(key, text)
                p = p.copy(**{key: value})
            except ValueError as exc:
                default = GearboxParams.param[key].default
                # the link's text may be long: echo it cut short (as gearcore.params does)
                problems.append(f"{key}={_short(text)} from the link was not used ({exc}); "
                                f"{key} stays at {default!r}.")
        too_many = self.limit_message(p, scenario)
        if too_many:
            problems.append(f"The link's run was not used: {too_many} The defaults are shown.")
            p, scenario = gearcore.preset("default"), "steady"
        if ref_args:
            self.link_reference = self._parse_reference(ref_args, problems)
        self._p = p
        self._hold = True
        try:
            self.scenario = scenario
        finally:
            self._hold = False
        self.view = view
        if problems:
            self._say(" ".join(problems), "warning")
        self.values = self._p.to_dict()
        if request:
            self.request()
        return problems

    def _parse_reference(self, args, problems):
        """(GearboxParams, scenario) of a pinned reference from its ``ref.`` arguments, or
        None (with the reason in `problems`): a reference is drawn as the link had it, or
        not at all."""
        scenario = args.pop("scenario", "steady")
        if scenario not in SCENARIOS:
            problems.append(f"ref.scenario={_short(scenario)} is not known (allowed: steady, "
                            "full); no reference was pinned.")
            return None
        p = gearcore.preset("default")
        for key, text in args.items():
            if key not in GearboxParams.names():
                problems.append(f"ref.{_short(key)} is not a parameter; no reference was pinned.")
                return None
            try:
                p = p.copy(**{key: _parse_value(key, text)})
            except ValueError as exc:
                problems.append(f"ref.{key}={_short(text)} from the link was not used ({exc}); "
                                "no reference was pinned.")
                return None
        too_many = self.limit_message(p, scenario)
        if too_many:
            problems.append(f"The link's reference was not pinned: {too_many}")
            return None
        return p, scenario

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

    # -- requests and results ---------------------------------------------
    @param.depends("scenario", watch=True)
    def _scenario_changed(self):
        if self._hold:
            return
        too_many = self.limit_message(self._p, self.scenario)
        if too_many:
            old = "full" if self.scenario == "steady" else "steady"
            self._hold = True
            try:
                self.scenario = old
            finally:
                self._hold = False
            self._refuse(too_many)
            return
        self.request()

    def request(self):
        """Ask for a solve of the current parameters and scenario (the newest wins)."""
        n = expected_samples(self._p, self.scenario)
        if n > MAX_SAMPLES:
            self._say(f"This {self.scenario} run would record about {n:,} samples; the dashboard "
                      f"draws at most {MAX_SAMPLES:,}. Lower samples_per_mesh, show_mesh or the "
                      "period durations.", "warning")
            return None
        self.generation += 1
        req = Request(self.generation, self._p.to_dict(), self.scenario)
        self.progress = 0.0
        self.busy = True
        if self._submit is None:
            self.requests.append(req)
        else:
            self._submit(req)
        return req

    def is_stale(self, generation, scenario):
        """True if the answer to request `generation` must not be drawn (see module doc)."""
        if generation <= self.shown_generation:
            return True
        if scenario != self.scenario:
            return True
        if scenario == "full" and generation != self.generation:
            return True
        return False

    def accept(self, run):
        """Show `run` unless it is stale; returns True if it is shown."""
        self._done = max(self._done, run.generation)
        stale = self.is_stale(run.generation, run.scenario)
        if not stale:
            self.param.update(run=run, shown_generation=run.generation)
            if self.message_kind == "danger":
                self._clear_message_if("danger")
        self._update_busy()
        return not stale

    def fail(self, generation, text, kind="danger"):
        """A request failed; shown only if it was the newest (settings and plots are kept)."""
        self._done = max(self._done, generation)
        if generation == self.generation and text:
            self._say(text, kind)
        self._update_busy()

    def set_progress(self, generation, fraction):
        if generation == self.generation:
            self.progress = min(max(float(fraction), 0.0), 1.0)

    def _update_busy(self):
        self.busy = self._done < self.generation

    # -- comparing ----------------------------------------------------------
    def pin(self):
        """Keep the shown run as the grey reference."""
        if self.run is None:
            self._say("Nothing to pin yet.", "info")
            return False
        self.reference = self.run
        return True

    def clear_pin(self):
        self.reference = None

    # -- status -------------------------------------------------------------
    def status(self):
        """The status line of the shown run ('' if none)."""
        if self.run is None:
            return ""
        m = self.run.meta
        N = m["N"]
        reg = regime(N)
        wall = m.get("solver", {}).get("wall_time_s", float("nan"))
        return (f"mesh frequency f_mesh = {m['f_mesh']:.4g} Hz at {m['n_op_rpm']:.5g} rpm · "
                f"mesh-mode natural frequency f_n = {m['f_n']:.4g} Hz (T_n = {m['T_n'] * 1e3:.4g} ms) · "
                f"N = f_mesh/f_n = {N:.3g}: {reg} resonance · "
                f"solved in {wall * 1e3:.0f} ms ({self.run.scenario}, {len(self.run.signals['t']):,} samples)")

    # -- messages -----------------------------------------------------------
    def _say(self, text, kind="info"):
        self.param.update(message=text, message_kind=kind)

    def _clear_message_if(self, *kinds):
        if self.message and self.message_kind in kinds:
            self.message = ""

    def clear_message(self):
        self.message = ""


def params_query(values):
    """name -> URL text of the parameters in `values` that differ from the defaults."""
    q = {}
    for name, v in values.items():
        if name in GearboxParams.names() and v != GearboxParams.param[name].default:
            q[name] = json.dumps(v, separators=(",", ":")) if isinstance(v, list) else (
                repr(v) if isinstance(v, float) else str(v))
    return q


def _parse_value(name, text):
    """A URL text as the type of parameter `name` (ValueError if it cannot be)."""
    par = GearboxParams.param[name]
    text = text.strip()
    if name == "faults":
        try:
            v = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ValueError(f"not valid JSON: {exc.msg}") from None
        except RecursionError:
            raise ValueError("not valid JSON: nested too deeply") from None
        return v
    if name == "A":
        if text == "auto":
            return "auto"
        try:
            return float(text)
        except ValueError:
            raise ValueError('A must be "auto" or a number') from None
    if isinstance(par, param.Integer):
        try:
            f = float(text)
        except ValueError:
            raise ValueError(f"{name} must be an integer") from None
        if not math.isfinite(f) or f != int(f):
            raise ValueError(f"{name} must be an integer")
        return int(f)
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"{name} must be a number") from None
