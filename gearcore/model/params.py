"""Every parameter of the model, declared once (docs/model.md, sections 3-13).

`GearboxParams` is the single declaration of the model's inputs: name, default
(docs/model.md section 13), bounds (the physically sensible range a slider offers),
unit and a one-line doc.  The API, the JSON files, the command line and the
dashboard's widgets are all generated from it.

Validation happens on construction and on every change: a value out of range,
of the wrong type, NaN or infinite, or a combination that breaks one of the
cross-conditions (see `check_conditions`) raises a `ValueError` whose message
names the parameter, the value and what is allowed.  A rejected change leaves
the object as it was.
"""

from __future__ import annotations

import copy
import difflib
import json
import math
import numbers
import os
import reprlib
import stat
from pathlib import Path

import numpy as np
import param

from .figures import FIGURE_PRESETS
from .geometry import gear_geometry
from .motor import breakdown_slip, operating_slip

__all__ = [
    "GearboxParams",
    "PRESETS",
    "preset",
    "presets",
    "check_conditions",
    "FAULT_KINDS",
    "FAULT_RANGES",
    "parse_A",
    "MAX_PARAMS_FILE_BYTES",
]

#: Fault kinds of docs/model.md section 8 and the keys each takes.
FAULT_KINDS = {
    "stiffness": {"tooth": int, "factor": float},
    "broken": {"tooth": int},
    "pitting": {"tooth": int, "depth_um": float, "start": float, "end": float},
}
#: The range of each number of a fault (docs/model.md section 8), inclusive: the stiffness
#: factor left to a cracked tooth [-], the pit's depth [um] and its start and end as
#: fractions of the mesh period [-].  The dashboard's fault sliders take their bounds here.
FAULT_RANGES = {
    "factor": (0.0, 1.0),
    "depth_um": (0.0, 1000.0),
    "start": (0.0, 1.0),
    "end": (0.0, 1.0),
}
MAX_FAULTS = 64
#: Largest parameter file accepted (bytes); a real one is about 1.5 kB.
MAX_PARAMS_FILE_BYTES = 1_000_000


def _num(v):
    """A bound as text: integers exactly, floats in short form."""
    return str(v) if isinstance(v, numbers.Integral) else f"{v:g}"


def _range_text(name, bounds, inclusive):
    lo, hi = bounds
    parts = []
    if lo is not None:
        parts.append(f"{_num(lo)} {'<=' if inclusive[0] else '<'} ")
    parts.append(name)
    if hi is not None:
        parts.append(f" {'<=' if inclusive[1] else '<'} {_num(hi)}")
    return "".join(parts)


#: Deepest nesting accepted in a value (faults are a list of objects: depth 2).
MAX_DEPTH = 8


def _plain(value, depth=0):
    """numpy scalars (and containers of them) as plain Python values, so JSON can hold them."""
    if depth > MAX_DEPTH:
        raise ValueError(f"A parameter value is nested too deeply (more than {MAX_DEPTH} levels); "
                         "allowed: numbers, \"auto\" for A, and a list of fault objects.")
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, list):
        return [_plain(v, depth + 1) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v, depth + 1) for k, v in value.items()}
    return value


def _copy_value(value):
    """A deep copy of a parameter value (numbers and strings are immutable: themselves)."""
    if type(value) in (int, float, str, bool) or value is None:
        return value
    return copy.deepcopy(value)


#: Parameter names of each class, in declaration order (filled on first use).
_NAMES = {}

_REPR = reprlib.Repr()
_REPR.maxstring = 60
_REPR.maxother = 60
_REPR.maxlist = 6
_REPR.maxdict = 6
_REPR.maxlevel = 3


def _short(value):
    """A rejected value as it appears in a message: its repr, cut to about 60 characters."""
    return _REPR.repr(value)


class _CheckedNumber:
    """Validation with messages that name the parameter, the value and the range."""

    _integer = False

    def _allowed(self):
        """The allowed range as it appears in a message, e.g. ``0 <= g <= 0.8``."""
        name = self.name or "value"
        unit = (self.metadata or {}).get("unit", "")
        allowed = _range_text(name, self.bounds, self.inclusive_bounds) if self.bounds else name
        if unit and unit != "-":
            allowed += f" [{unit}]"
        return allowed

    def _validate(self, val):
        # the message text is built only when a value is rejected (this runs for every
        # parameter of every construction)
        name = self.name or "value"
        if val is None and self.allow_None:
            return
        if isinstance(val, bool) or not isinstance(val, numbers.Real):
            kind = "an integer" if self._integer else "a number"
            raise ValueError(
                f"Parameter '{name}' must be {kind}, not {_short(val)} "
                f"({type(val).__name__}); allowed: {self._allowed()}."
            )
        if self._integer and not isinstance(val, numbers.Integral):
            raise ValueError(
                f"Parameter '{name}' must be an integer, not {_short(val)}; allowed: "
                f"{self._allowed()}."
            )
        if not math.isfinite(val):
            raise ValueError(f"Parameter '{name}' must be finite, not {_short(val)}; allowed: "
                             f"{self._allowed()}.")
        if self.bounds is not None:
            lo, hi = self.bounds
            inc_lo, inc_hi = self.inclusive_bounds
            bad = (lo is not None and (val < lo if inc_lo else val <= lo)) or (
                hi is not None and (val > hi if inc_hi else val >= hi)
            )
            if bad:
                raise ValueError(
                    f"Parameter '{name}' = {_short(val)} is out of range; allowed: "
                    f"{self._allowed()}."
                )


class Quantity(_CheckedNumber, param.Number):
    """A real-valued physical quantity; its unit is in ``metadata['unit']``."""


class Count(_CheckedNumber, param.Integer):
    """An integer parameter (teeth, seeds, numbers of mesh periods)."""

    _integer = True


def _q(default, bounds, unit, doc, *, step=None, inclusive=(True, True), log=False, label=None):
    cls = Count if isinstance(default, int) and not isinstance(default, bool) and unit in ("", "-", "teeth", "mesh periods", "samples") else Quantity
    return cls(
        default=default,
        bounds=bounds,
        inclusive_bounds=inclusive,
        step=step,
        doc=doc,
        label=label,
        metadata={"unit": unit, "log": log},
    )


_A_ALLOWED = "Parameter 'A' must be \"auto\" or a finite number >= 0 [N m], not {}."


class _AutoOrNumber(param.Parameter):
    """``A``: the string "auto" or a non-negative number [N m]."""

    def _validate(self, val):
        if val == "auto" and isinstance(val, str):
            return
        if isinstance(val, bool) or not isinstance(val, numbers.Real) or not math.isfinite(val) or val < 0:
            raise ValueError(_A_ALLOWED.format(_short(val)))


def parse_A(text):
    """The value of ``A`` from text (the command line, an address, a text box): "auto" or a number.

    Only the reading: the number's range is checked by the declaration (`GearboxParams`).

    Raises
    ------
    ValueError
        Naming A and what is allowed, if the text is neither "auto" nor a number.
    """
    s = str(text).strip()
    if s == "auto":
        return "auto"
    try:
        return float(s)
    except ValueError:
        raise ValueError(_A_ALLOWED.format(_short(s))) from None


def _validate_fault(i, fault, z1=None):
    where = f"faults[{i}]"
    if not isinstance(fault, dict):
        raise ValueError(f"Parameter '{where}' must be an object such as "
                         f'{{"kind": "broken", "tooth": 3}}, not {_short(fault)}.')
    kind = fault.get("kind")
    if kind not in FAULT_KINDS:
        raise ValueError(f"Parameter '{where}.kind' = {_short(kind)} is not known; allowed: "
                         + ", ".join(repr(k) for k in FAULT_KINDS) + ".")
    keys = FAULT_KINDS[kind]
    for key in fault:
        if key != "kind" and key not in keys:
            raise ValueError(f"Parameter '{where}.{key}' is not known for kind {_short(kind)}; "
                             f"allowed keys: kind, {', '.join(keys)}.")
    for key, typ in keys.items():
        if key not in fault:
            raise ValueError(f"Parameter '{where}.{key}' is missing (kind {_short(kind)} needs "
                             f"{', '.join(keys)}).")
        val = fault[key]
        if isinstance(val, bool) or not isinstance(val, numbers.Real) or not math.isfinite(val):
            raise ValueError(f"Parameter '{where}.{key}' must be a finite number, not {_short(val)}.")
        if typ is int:
            if not isinstance(val, numbers.Integral):
                raise ValueError(f"Parameter '{where}.{key}' must be an integer, not {_short(val)}.")
            if z1 is not None and not 0 <= val < z1:
                raise ValueError(f"Parameter '{where}.tooth' = {_short(val)} is out of range; "
                                 f"allowed: 0 <= tooth <= {z1 - 1} (pinion teeth, z1 = {z1}).")
        else:
            lo, hi = FAULT_RANGES[key]
            if not lo <= val <= hi:
                raise ValueError(f"Parameter '{where}.{key}' = {_short(val)} is out of range; "
                                 f"allowed: {lo:g} <= {key} <= {hi:g}.")
    if kind == "pitting" and not fault["start"] < fault["end"]:
        raise ValueError(f"Parameters '{where}.start' = {_short(fault['start'])} and '{where}.end' = "
                         f"{_short(fault['end'])}: allowed 0 <= start < end <= 1.")


class _Faults(param.List):
    """The list of local faults (docs/model.md section 8)."""

    def _validate(self, val):
        if not isinstance(val, list):
            raise ValueError(f"Parameter 'faults' must be a list, not {type(val).__name__}.")
        if len(val) > MAX_FAULTS:
            raise ValueError(f"Parameter 'faults' has {len(val)} entries; allowed: at most {MAX_FAULTS}.")
        # the tooth range needs z1: check_conditions checks it with the other values
        for i, f in enumerate(val):
            _validate_fault(i, f)


class GearboxParams(param.Parameterized):
    """Parameters of the four-inertia torsional gearbox model (docs/model.md section 13).

    Every value is SI unless the name ends in a unit (``_um``, ``_rpm``,
    ``_deg``, ``_mm``).  Construct with keywords, ``from_dict`` or
    ``from_json``; change with attribute assignment or `update`.
    """

    # --- geometry (section 3) ---
    z1 = _q(20, (8, 150), "teeth", "Number of pinion teeth.")
    z2 = _q(60, (8, 400), "teeth", "Number of wheel teeth.")
    module_mm = _q(8.0, (0.5, 30.0), "mm", "Module of the gear pair.", step=0.5)
    pressure_angle_deg = _q(20.0, (14.5, 30.0), "deg", "Pressure angle alpha.", step=0.5)
    # --- inertias and shafts (sections 1-2) ---
    I_s = _q(0.8, (1e-5, 1e3), "kg m^2", "Moment of inertia of the motor rotor.", log=True)
    I_1p = _q(0.05, (1e-6, 1e2), "kg m^2", "Moment of inertia of the pinion.", log=True)
    I_2p = _q(4.0, (1e-6, 1e3), "kg m^2", "Moment of inertia of the wheel.", log=True)
    I_m = _q(20.0, (1e-6, 1e4), "kg m^2", "Moment of inertia of the driven machine.", log=True)
    k1 = _q(2.0e5, (1e2, 1e9), "N m/rad", "Torsional stiffness of the motor-pinion shaft.", log=True)
    k2 = _q(5.0e6, (1e2, 1e9), "N m/rad", "Torsional stiffness of the wheel-machine shaft.", log=True)
    C_s = _q(50.0, (0.0, 1e5), "N m s/rad", "Damping of the coupling between motor and pinion.", step=1.0)
    # --- mesh stiffness (section 5) ---
    C = _q(2.0e9, (1e6, 1e11), "N/m", "Mesh stiffness with two tooth pairs in contact.", log=True)
    g = _q(0.4, (0.0, 0.8), "-", "Relative stiffness drop in single-pair contact.", step=0.01)
    a_k = _q(0.25, (0.0, 1.0), "-", "Start of the rise to single contact (fraction of T).", step=0.01)
    b_k = _q(0.35, (0.0, 1.0), "-", "Start of single contact (fraction of T).", step=0.01)
    c_k = _q(0.65, (0.0, 1.0), "-", "End of single contact (fraction of T).", step=0.01)
    C_h = _q(1.6e4, (0.0, 1e6), "N s/m", "Mesh damping along the line of action.", step=100.0)
    # --- backlash, friction (sections 4, 7) ---
    l_um = _q(100.0, (0.0, 500.0), "um", "Half clearance (backlash) along the line of action.", step=1.0)
    mu = _q(0.05, (0.0, 0.3), "-", "Coefficient of tooth friction.", step=0.005)
    v_eps = _q(0.01, (1e-4, 1.0), "m/s", "Sliding speed that smooths the friction sign change.",
               inclusive=(True, True), log=True)
    pitch_point = _q(0.5, (0.0, 1.0), "-", "Position of the pitch point in the mesh period.", step=0.01)
    # --- error mode (section 6) ---
    a_e = _q(0.5, (0.0, 1.0), "-", "Position of the tooth error maximum in the mesh period.",
             step=0.01, inclusive=(False, False))
    e1_um = _q(10.0, (-100.0, 100.0), "um", "Maximum tooth error e1 (may be negative).", step=0.5)
    r = _q(0.0, (0.0, 1.0), "-", "Coefficient of random tooth-to-tooth error change.", step=0.01)
    seed = _q(0, (0, 2**32 - 1), "-", "Seed of the random tooth errors l_i.")
    # --- motor (section 9) ---
    n_sync_rpm = _q(1000.0, (60.0, 6000.0), "rpm", "Synchronous speed of the motor.", step=10.0)
    n_rated_rpm = _q(980.0, (30.0, 6000.0), "rpm", "Rated speed of the motor.", step=1.0)
    M_rated = _q(1950.0, (0.1, 1e6), "N m", "Rated motor torque.", log=True)
    breakdown_ratio = _q(2.5, (1.0, 5.0), "-", "Breakdown torque over rated torque.",
                         step=0.05, inclusive=(False, True))
    # --- load (section 10) ---
    load_factor = _q(1.0, (0.01, 3.0), "-", "Nominal load over rated load.", step=0.01)
    idle_load_factor = _q(0.05, (0.0, 1.0), "-", "Idle drag over nominal load (full run).", step=0.01)
    t_runup = _q(1.0, (0.0, 10.0), "s", "Duration of period 1, run-up.", step=0.1, inclusive=(False, True))
    t_free = _q(0.5, (0.0, 10.0), "s", "Duration of period 2, free rotation.", step=0.1)
    t_ramp = _q(1.0, (0.0, 10.0), "s", "Duration of period 3, rising load.", step=0.1)
    t_const = _q(1.0, (0.0, 10.0), "s", "Duration of period 4, constant load.", step=0.1,
                 inclusive=(False, True))
    settle_mesh = _q(50, (0, 5000), "mesh periods", "Mesh periods left to settle before recording (steady).")
    show_mesh = _q(60, (1, 5000), "mesh periods", "Mesh periods recorded (steady).")
    samples_per_mesh = _q(128, (4, 2048), "samples", "Output samples per mesh period.")
    # --- outputs (section 11) ---
    A = _AutoOrNumber(default="auto", doc='Constant of A_d in N m, or "auto".',
                      metadata={"unit": "N m"})
    # --- local faults (section 8) ---
    faults = _Faults(default=[], doc="Local faults: list of {kind, tooth, ...}.",
                     metadata={"unit": ""})

    def __init__(self, **values):
        values, _ = self._check(values)
        object.__setattr__(self, "_gc_bulk", True)
        try:
            super().__init__(**{k: _copy_value(v) for k, v in values.items()})
        finally:
            object.__setattr__(self, "_gc_bulk", False)

    @classmethod
    def _check(cls, values):
        """Validate given values: (the values as plain Python, all values with defaults)."""
        names = cls._names()
        unknown = [k for k in values if k not in names]
        if unknown:
            raise ValueError(_unknown_message(unknown[0]))
        values = {k: _plain(v) for k, v in values.items()}
        params = cls.param
        for k, v in values.items():
            params[k]._validate(v)
        merged = {n: _copy_value(params[n].default) for n in names if n not in values}
        merged.update(values)
        check_conditions(merged)
        return values, merged

    @classmethod
    def validated(cls, values):
        """Check a mapping as `from_dict` does and return every value as a plain dict.

        The same checks and messages as the constructor, and the same result as
        ``from_dict(values).to_dict()``, without building the object (for code
        that needs only the values, such as each run of a sweep).
        """
        if not isinstance(values, dict):
            raise ValueError(f"Parameters must be a JSON object of name: value, not {type(values).__name__}.")
        _, merged = cls._check(values)
        return {n: _copy_value(merged[n]) for n in cls._names()}

    # -- names, dicts, files -------------------------------------------------
    @classmethod
    def names(cls):
        """The parameter names, in declaration order."""
        return list(cls._names())

    @classmethod
    def _names(cls):
        # the declaration is fixed once the class exists: list the names once per class
        names = _NAMES.get(cls)
        if names is None:
            names = _NAMES[cls] = tuple(n for n in cls.param if n != "name")
        return names

    @classmethod
    def unit(cls, name):
        """The unit of parameter `name` ("-" for a pure number)."""
        return cls.param[name].metadata.get("unit", "")

    def to_dict(self):
        """All values as a plain, JSON-ready dictionary (a deep copy)."""
        return {n: _copy_value(getattr(self, n)) for n in self._names()}

    @classmethod
    def from_dict(cls, values):
        """Build from a mapping; missing names take defaults, unknown names are an error."""
        if not isinstance(values, dict):
            raise ValueError(f"Parameters must be a JSON object of name: value, not {type(values).__name__}.")
        return cls(**values)

    def to_json(self, path=None, indent=2):
        """The parameters as JSON text; written to `path` if given."""
        text = json.dumps(self.to_dict(), indent=indent)
        if path is not None:
            Path(path).write_text(text + "\n")
        return text

    @classmethod
    def from_json(cls, source):
        """Build from a JSON file path or JSON text."""
        text, what = _read_text(source)
        try:
            values = json_loads(text)
        except json.JSONDecodeError as exc:
            raise ValueError(f"{what} is not valid JSON: {exc.msg} at line {exc.lineno}, "
                             f"column {exc.colno}.") from None
        except RecursionError:
            raise ValueError(f"{what} is nested too deeply; allowed: an object of "
                             "name: value with a list of fault objects.") from None
        if not isinstance(values, dict):
            raise ValueError(f"{what} must hold a JSON object of name: value, not "
                             f"{type(values).__name__}.")
        return cls.from_dict(values)

    def copy(self, **changes):
        """A validated copy with some values changed."""
        values = self.to_dict()
        values.update(changes)
        return type(self)(**values)

    # -- validated changes ---------------------------------------------------
    def update(self, **changes):
        """Change several values at once; all are checked together before any is set."""
        names = self._names()
        unknown = [k for k in changes if k not in names]
        if unknown:
            raise ValueError(_unknown_message(unknown[0]))
        changes = {k: _plain(v) for k, v in changes.items()}
        for k, v in changes.items():
            self.param[k]._validate(v)
        merged = self.to_dict()
        merged.update(changes)
        check_conditions(merged)
        object.__setattr__(self, "_gc_bulk", True)
        try:
            self.param.update(**copy.deepcopy(changes))
        finally:
            object.__setattr__(self, "_gc_bulk", False)

    def __setattr__(self, name, value):
        if name in type(self).param and name != "name" and not getattr(self, "_gc_bulk", True):
            value = _plain(value)
            self.param[name]._validate(value)
            merged = self.to_dict()
            merged[name] = value
            check_conditions(merged)
        super().__setattr__(name, value)

    def __eq__(self, other):
        return isinstance(other, GearboxParams) and self.to_dict() == other.to_dict()

    __hash__ = None

    def __repr__(self):
        changed = {k: v for k, v in self.to_dict().items() if v != self.param[k].default}
        inner = ", ".join(f"{k}={_short(v)}" for k, v in changed.items())
        return f"GearboxParams({inner})"

    __str__ = __repr__


def _unknown_message(key):
    names = GearboxParams.names()
    key = str(key)
    close = difflib.get_close_matches(key[:100], names, n=1)
    hint = f" (did you mean '{close[0]}'?)" if close else ""
    if len(key) > 60:
        key = key[:57] + "..."
    return f"Unknown parameter '{key}'{hint}; known parameters: {', '.join(names)}."


def _looks_like_json(text):
    stripped = text.strip()
    return stripped == "" or stripped[0] in '{["' or stripped in ("null", "true", "false") or \
        stripped[0].isdigit() or stripped[0] == "-"


def read_text_file(path, max_bytes, what):
    """The text of a regular file of at most `max_bytes` bytes (UTF-8); ValueError otherwise.

    Checked before anything is read: a FIFO or a device (``/dev/zero``,
    ``/dev/urandom``) is refused from its type, so opening it never blocks and
    reading it never runs on; a file whose size on disk says 0 (``/proc``) is
    read only up to the limit.  `what` names the file in the messages.
    """

    path = Path(path)
    try:
        st = os.stat(path)
    except (OSError, ValueError) as exc:
        raise ValueError(f"{what} cannot be read: {getattr(exc, 'strerror', None) or exc}.") from None
    if not stat.S_ISREG(st.st_mode):
        kind = ("a folder" if stat.S_ISDIR(st.st_mode) else "a pipe (FIFO)" if stat.S_ISFIFO(st.st_mode)
                else "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else
                "not a regular file")
        raise ValueError(f"{what} cannot be read: it is {kind}; allowed: a regular file of at "
                         f"most {max_bytes} bytes.")
    if st.st_size > max_bytes:
        raise ValueError(f"{what} is {st.st_size} bytes; allowed: at most {max_bytes} bytes.")
    try:
        with open(path, "rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise ValueError(f"{what} cannot be read: {exc.strerror}.") from None
    if len(data) > max_bytes:
        raise ValueError(f"{what} is over {max_bytes} bytes; allowed: at most {max_bytes} bytes.")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"{what} is not UTF-8 text; allowed: a JSON text file.") from None


class _LongInteger(str):
    """An integer of JSON text too long for Python to read (over 4300 digits), kept as its
    text so that the parameter's own check names it (`json_loads`)."""

    def __repr__(self):
        return f"{self[:12]}...{self[-4:]}"


_LongInteger.__name__ = "an integer over 4300 digits"


def _parse_int(text):
    try:
        return int(text)
    except ValueError:  # past Python's limit on integer parsing (sys.get_int_max_str_digits)
        return _LongInteger(text)


def json_loads(text):
    """`json.loads` that reads an integer too long for Python as a `_LongInteger` (refused,
    with the parameter's name, by the parameter's check) instead of failing the whole text."""
    return json.loads(text, parse_int=_parse_int)


def _read_text(source):
    """(text, description) of a parameter source: a file path, or JSON text itself."""
    if not isinstance(source, (str, Path)):
        raise ValueError(f"Parameters must come from a file path or JSON text, not "
                         f"{type(source).__name__}.")
    if isinstance(source, Path) or not _looks_like_json(source):
        what = f"Parameter file '{source}'"
        return read_text_file(source, MAX_PARAMS_FILE_BYTES, what), what
    if len(source) > MAX_PARAMS_FILE_BYTES:
        raise ValueError(f"Parameter text is {len(source)} characters; allowed: at most "
                         f"{MAX_PARAMS_FILE_BYTES}.")
    return source, "Parameter text"


def check_conditions(v):
    """Check the conditions that tie several parameters together.

    Parameters
    ----------
    v : dict
        Name -> value for every parameter (each already in its own range).

    Raises
    ------
    ValueError
        Naming the parameter(s), the values and what is allowed.
    """
    a, b, c = v["a_k"], v["b_k"], v["c_k"]
    if not a <= b:
        raise ValueError(f"Parameters a_k = {_short(a)}, b_k = {_short(b)}: allowed a_k <= b_k <= c_k.")
    if not b <= c:
        raise ValueError(f"Parameters b_k = {_short(b)}, c_k = {_short(c)}: allowed a_k <= b_k <= c_k.")
    if not c + (b - a) <= 1.0 + 1e-12:
        raise ValueError(f"Parameters a_k, b_k, c_k = {_short(a)}, {_short(b)}, {_short(c)}: allowed "
                         f"c_k + (b_k - a_k) <= 1, here {c + b - a:g}.")
    if not 0.0 < v["a_e"] < 1.0:
        raise ValueError(f"Parameter 'a_e' = {_short(v['a_e'])} is out of range; allowed: 0 < a_e < 1.")
    if not v["breakdown_ratio"] > 1.0:
        raise ValueError(f"Parameter 'breakdown_ratio' = {_short(v['breakdown_ratio'])} is out of range; "
                         "allowed: breakdown_ratio > 1.")
    if not v["n_rated_rpm"] < v["n_sync_rpm"]:
        raise ValueError(f"Parameters n_rated_rpm = {_short(v['n_rated_rpm'])}, n_sync_rpm = "
                         f"{_short(v['n_sync_rpm'])}: allowed n_rated_rpm < n_sync_rpm.")
    if not v["load_factor"] < v["breakdown_ratio"]:
        raise ValueError(f"Parameter 'load_factor' = {_short(v['load_factor'])} exceeds the motor's breakdown "
                         f"torque; allowed: load_factor < breakdown_ratio = {_short(v['breakdown_ratio'])} "
                         "(no operating point otherwise).")
    # The operating point must turn the motor forwards: the Kloss slip at the load
    # (the torque load_factor*M_rated, breakdown at breakdown_ratio*M_rated) below 1.
    lam, lf = v["breakdown_ratio"], v["load_factor"]
    s_op = operating_slip(lf, lam, breakdown_slip(v["n_sync_rpm"], v["n_rated_rpm"], lam))
    if not s_op < 1.0:
        raise ValueError(
            f"Parameters n_rated_rpm = {_short(v['n_rated_rpm'])}, n_sync_rpm = {_short(v['n_sync_rpm'])}, "
            f"load_factor = {_short(lf)}: the motor's operating slip would be {s_op:.3g}, so the motor "
            "would not turn forwards; allowed: operating slip < 1 (raise n_rated_rpm towards n_sync_rpm "
            "or lower load_factor).")
    faults = v["faults"]
    if not isinstance(faults, list):
        raise ValueError(f"Parameter 'faults' must be a list, not {type(faults).__name__}.")
    for i, f in enumerate(faults):
        _validate_fault(i, f, v["z1"])
    # Friction arms (section 7): every arm that carries load must be positive.
    alpha = math.radians(v["pressure_angle_deg"])
    r1, r2, _, p_b = gear_geometry(v["z1"], v["z2"], v["module_mm"], v["pressure_angle_deg"])
    pp = v["pitch_point"]
    # (gear, its index, its base radius, the contact's furthest reach [p_b], as text, and its edge)
    for gear, k, r, reach, text, edge in (("pinion", 1, r1, 1 + pp - c, "1 + pitch_point - c_k", "c_k"),
                                          ("wheel", 2, r2, 1 + b - pp, "1 + b_k - pitch_point", "b_k")):
        need = reach * p_b
        if not r * math.tan(alpha) > need:
            raise ValueError(
                f"Parameters pitch_point = {_short(pp)}, {edge} = {_short(v[edge])}, z{k} = {_short(v[f'z{k}'])}, "
                f"pressure_angle_deg = {_short(v['pressure_angle_deg'])}: the {gear} friction arm must stay "
                f"positive, allowed r{k}*tan(alpha) > ({text})*p_b, here {r * math.tan(alpha) * 1e3:.2f} mm "
                f"<= {need * 1e3:.2f} mm.")


# ---------------------------------------------------------------------------
# Named parameter sets (docs/model.md section 13)
# ---------------------------------------------------------------------------
#: The named parameter sets: name -> {"doc": one line, "scenario": the default scenario,
#: "params": changes from the defaults}.  "default" and "chaari2012" are defined here;
#: the paper's figures follow, each entry the very mapping of `gearcore.model.figures.FIGURE_PRESETS`
#: (which adds the panels to draw).  `preset` looks a name up; `presets` lists them.
PRESETS = {
    "default": {
        "doc": "Industrial 200 kW, 1000 rpm drive, healthy gear, under resonance (docs/model.md 13).",
        "scenario": "steady",
        "params": {},
    },
    "chaari2012": {
        "doc": "Laboratory rig of Chaari, Bartelmus, Zimroz et al., Shock and Vibration 19(4), 2012.",
        "scenario": "steady",
        "params": {
            "z1": 20, "z2": 40, "module_mm": 3.0,
            "I_s": 4.3e-3, "I_1p": 2.7e-4, "I_2p": 2.7e-3, "I_m": 4.5e-3,
            "k1": 1e5, "k2": 1e5, "C": 2.1e8, "g": 0.614,
            "C_h": 845.0, "C_s": 0.0, "l_um": 20.0, "e1_um": 2.0,
            "n_sync_rpm": 1500.0, "n_rated_rpm": 1470.0, "M_rated": 13.0, "breakdown_ratio": 2.46,
        },
    },
    **FIGURE_PRESETS,
}


def presets():
    """The named parameter sets: name -> one-line description."""
    return {name: p["doc"] for name, p in PRESETS.items()}


def preset(name, **overrides):
    """The named parameter set `name` as a `GearboxParams`, with optional overrides."""
    if name not in PRESETS:
        raise ValueError(f"Unknown preset '{name}'; allowed: {', '.join(PRESETS)}.")
    values = copy.deepcopy(PRESETS[name]["params"])
    values.update(overrides)
    return GearboxParams(**values)
