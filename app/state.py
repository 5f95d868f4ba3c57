"""Session state of the dashboard: parameters, scenario, the shown and pinned runs.

A plain `param.Parameterized` (no panel import), so it can be tested without a
browser.  Data flows one way: a control calls a method here, which validates the
change with `gearcore.GearboxParams` and hands one request to the session's
runner (`app.runner.SessionRunner`, created and owned here); the runner hands
the answer back to `_answered`, the one entry of results, which makes it the
`Run` shown (a `gearcore.Result`) through `accept` / `fail`, and the views watch
`run`, `busy`, `progress` and `message`.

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
import logging
import math
from dataclasses import dataclass

import param

import gearcore
from gearcore import GearboxParams
from gearcore.model.geometry import mesh_period
from gearcore.model.params import MAX_PARAMS_FILE_BYTES

from .link import REF_PREFIX, SCENARIOS, VIEW_KEYS, params_query
from .run import RESONANCE_BAND, Run, as_run, regime
from .runner import BUSY_MESSAGE, SessionRunner
from .state_address import AddressMixin
from .state_pin import PinMixin

__all__ = ["DashboardState", "Request", "Run", "as_run", "regime", "RESONANCE_BAND", "SCENARIOS",
           "MAX_SAMPLES", "expected_samples", "VIEW_KEYS", "REF_PREFIX", "params_query",
           "params_from_file"]

#: Each request and its fate, at DEBUG: shown with GEARCORE_LOG_SOLVES=1 (app_hooks.py)
log = logging.getLogger("gearcore.app")

#: Largest run the dashboard asks for (samples); beyond it the request is refused.
MAX_SAMPLES = 3_000_000


def expected_samples(p, scenario):
    """Samples a run of `scenario` would record, from the nominal mesh period (MODEL.md 11)."""
    if scenario == "steady":
        return p.show_mesh * p.samples_per_mesh
    # nominal T from the synchronous speed: a slight overestimate of the samples
    T = mesh_period(2 * math.pi * p.n_sync_rpm / 60, p.z1)
    return int((p.t_runup + p.t_free + p.t_ramp + p.t_const) / T * p.samples_per_mesh) + 1


def params_from_file(data, filename="parameters"):
    """The parameters in the bytes (or text) of a JSON file; ValueError saying why not.

    The message names the file and ends "Nothing was changed." (a bad file changes
    nothing): over MAX_PARAMS_FILE_BYTES, not UTF-8 text, not a JSON object, or a
    value the declaration refuses.
    """
    if len(data) > MAX_PARAMS_FILE_BYTES:
        raise ValueError(f"'{filename}' is {len(data)} bytes; a parameter file may have at most "
                         f"{MAX_PARAMS_FILE_BYTES} bytes. Nothing was changed.")
    try:
        text = data.decode("utf-8") if isinstance(data, bytes) else str(data)
    except UnicodeDecodeError:
        raise ValueError(f"'{filename}' is not a text file. Nothing was changed.") from None
    if not text.lstrip().startswith("{"):
        raise ValueError(f"'{filename}' is not a JSON object of parameters. Nothing was changed.")
    try:
        return GearboxParams.from_json(text)
    except ValueError as exc:
        raise ValueError(f"'{filename}' was not loaded: {exc} Nothing was changed.") from None


@dataclass
class Request:
    """One solve asked for by a session."""

    generation: int
    params: dict
    scenario: str


class DashboardState(AddressMixin, PinMixin, param.Parameterized):
    """What one browser session sees and asks for.

    Its parts in files of their own: the address (`app.state_address.AddressMixin`:
    `query`, `apply_query`, `view`) and the pinned run (`app.state_pin.PinMixin`:
    `reference`, `pin`, `pin_params`).

    Parameters
    ----------
    pool : app.pool.SolverPool, optional
        The server's workers: the state creates this session's `runner` on it, hands
        it every request and takes its answers (`_answered`).
    call_soon : callable, optional
        ``call_soon(fn, *args)`` runs ``fn(*args)`` where the session's models may be
        changed (a browser session: its document's next tick); the runner answers from
        the event loop, outside that.  Default: at once.
    submit : callable, optional
        ``submit(Request)`` instead of a runner; called once per accepted change.
        With neither, the state records requests in `requests` (handy in tests).
    """

    scenario = param.Selector(default="steady", objects=list(SCENARIOS),
                              doc="steady: settled operation at the operating point; full: the "
                                  "four operating periods from rest.")
    x_unit = param.Selector(default="ms", objects=["ms", "T"], doc="Time axis in ms or in mesh periods T.")
    preset = param.Selector(default="default", objects=["default"], doc="Named parameter set.")
    values = param.Dict(default={}, doc="The current parameters (GearboxParams.to_dict()).")
    run = param.Parameter(default=None, doc="The run shown (Run) or None.")
    generation = param.Integer(default=0, doc="Number of the newest request.")
    shown_generation = param.Integer(default=0, doc="Number of the request whose run is shown.")
    busy = param.Boolean(default=False, doc="A request is not answered yet.")
    progress = param.Number(default=0.0, bounds=(0.0, 1.0), doc="Progress of the running full run.")
    message = param.String(default="", doc="A plain message for the user ('' for none).")
    message_kind = param.Selector(default="info", objects=["info", "warning", "danger"])

    def __init__(self, submit=None, pool=None, call_soon=None, **params):
        super().__init__(**params)
        self.param.preset.objects = list(gearcore.PRESETS)
        self._call_soon = call_soon or (lambda fn, *args: fn(*args))
        self.runner = None
        if pool is not None:
            self.runner = SessionRunner(pool, on_result=self._answered, on_error=self._failed,
                                        on_progress=self._progressed)
            submit = self.runner.submit
        self._submit = submit
        self.requests = []
        self._p = gearcore.preset(self.preset)
        self._done = 0  # newest generation answered (result or failure)
        self._hold = False  # set while a change sets the scenario itself (`_set_quietly`)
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
        if scenario is not None:
            self._set_quietly(scenario=scenario)
        if why:
            self._say(why, "info")
        self._after_change()
        return True

    def _set_quietly(self, **values):
        """Set `values` (scenario, preset) without the scenario watcher's request: the
        change that sets them makes its own."""
        self._hold = True
        try:
            self.param.update(**values)
        finally:
            self._hold = False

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
        self._set_quietly(preset=name)
        if self.replace_params(gearcore.preset(name), gearcore.PRESETS[name].get("scenario", "steady")):
            return True
        self._set_quietly(preset=old)
        return False

    def reset(self):
        """Back to the chosen preset's values."""
        self.replace_params(gearcore.preset(self.preset), why="")
        self._clear_message_if("warning", "danger", "info")

    def load_json(self, data, filename="parameters"):
        """Load parameters from the bytes of a JSON file; a bad file changes nothing."""
        if data is None:
            return False
        try:
            p = params_from_file(data, filename)
        except ValueError as exc:
            self._say(str(exc), "warning")
            return False
        return self.replace_params(p, why=f"Loaded the parameters of '{filename}'.")

    def params_json(self):
        """The current parameters as JSON text (what `gearcore simulate --params` reads)."""
        return self._p.to_json() + "\n"

    # -- requests and results ---------------------------------------------
    @param.depends("scenario", watch=True)
    def _scenario_changed(self):
        if self._hold:
            return
        too_many = self.limit_message(self._p, self.scenario)
        if too_many:
            self._set_quietly(scenario="full" if self.scenario == "steady" else "steady")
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
        log.debug("session %x: request %d (%s)", id(self), req.generation, req.scenario)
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

    # the runner's answers (on the event loop): onto the session, then shown or dropped
    def _answered(self, generation, scenario, answer):
        self._call_soon(self._take, generation, scenario, answer)

    def _take(self, generation, scenario, answer):
        shown = self.accept(as_run(generation, scenario, answer))
        log.debug("session %x: answer %d (%s) %s", id(self), generation, scenario,
                  "drawn" if shown else "stale, dropped")

    def _failed(self, generation, text):
        log.debug("session %x: request %d failed: %s", id(self), generation,
                  text or "(superseded)")
        kind = "warning" if text == BUSY_MESSAGE else "danger"
        self._call_soon(self.fail, generation, text, kind)

    def _progressed(self, generation, fraction):
        self._call_soon(self.set_progress, generation, fraction)

    def close(self):
        """The page closed: the runner frees its slot (and soon the memory)."""
        if self.runner is not None:
            self.runner.close()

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

    # -- status -------------------------------------------------------------
    def status(self):
        """The status line of the shown run ('' if none)."""
        return self.run.status() if self.run is not None else ""

    # -- messages -----------------------------------------------------------
    def _say(self, text, kind="info"):
        self.param.update(message=text, message_kind=kind)

    def _clear_message_if(self, *kinds):
        if self.message and self.message_kind in kinds:
            self.message = ""

    def clear_message(self):
        self.message = ""
