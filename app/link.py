"""What a page's address holds, read and written: the parameters that differ from the
defaults, the scenario, the time unit, the preset, the pinned reference (``ref.``
names) and the view (`VIEW_KEYS`).  Plain functions of text (no panel, no state):
the session state applies what `read_link` found and writes `link_query`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from urllib.parse import parse_qsl, urlencode

import param

import gearcore
from gearcore import GearboxParams
from gearcore.model.params import _short, parse_A

__all__ = ["Link", "read_link", "link_query", "params_query", "VIEW_KEYS", "REF_PREFIX",
           "SCENARIOS"]

SCENARIOS = ("steady", "full")
#: Keys of the address that hold the view (set by the page, checked by it when a link is
#: opened): zoom window "lo,hi" in the time unit, open tab, lesson step, compare choices,
#: the panels clipped to their 1st-99th percentile, the lessons whose task was revealed.
VIEW_KEYS = ("win", "tab", "lesson", "cmp", "diff", "clip", "done")
#: Prefix of the pinned reference's parameters (and scenario) in the address.
REF_PREFIX = "ref."


@dataclass
class Link:
    """What a link holds, read: every value checked, the problems in words."""

    params: GearboxParams
    scenario: str
    x_unit: str | None = None  # None: as it is
    preset: str | None = None
    view: dict = field(default_factory=dict)  # VIEW_KEYS -> text (checked by the page)
    ref_args: dict = field(default_factory=dict)  # the ``ref.`` names, without the prefix
    problems: list = field(default_factory=list)


def read_link(args, scenario="steady"):
    """A `Link` from URL arguments (name -> text, or the query text); a bad value is
    named in `problems` and left at its default.  `scenario`: the one in force."""
    link = Link(gearcore.preset("default"), scenario)
    problems, p = link.problems, link.params
    if isinstance(args, str):
        args = dict(parse_qsl(args.lstrip("?"), keep_blank_values=True))
    ref_args, view = {}, link.view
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
                link.preset = text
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
                link.x_unit = text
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
            # the link's text may be long: echo it cut short (as gearcore.model.params does)
            problems.append(f"{key}={_short(text)} from the link was not used ({exc}); "
                            f"{key} stays at {default!r}.")
    link.params, link.scenario, link.ref_args = p, scenario, ref_args
    return link


def read_reference(args, problems, limit_message):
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
    too_many = limit_message(p, scenario)
    if too_many:
        problems.append(f"The link's reference was not pinned: {too_many}")
        return None
    return p, scenario


def link_query(values, scenario, x_unit, preset, reference, view):
    """URL query text holding every value that differs from the defaults, the preset
    chosen, the pinned reference's parameters (``ref.`` names) and the view (VIEW_KEYS)."""
    q = params_query(values)
    if scenario != "steady":
        q["scenario"] = scenario
    if x_unit != "ms":
        q["x"] = x_unit
    if preset != "default":
        q["preset"] = preset
    if reference is not None:
        ref = params_query(reference.params)
        q.update({REF_PREFIX + k: v for k, v in ref.items()})
        q[REF_PREFIX + "scenario"] = reference.scenario
    q.update({k: str(v) for k, v in view.items() if k in VIEW_KEYS and v not in ("", None)})
    return urlencode(q)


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
        return parse_A(text)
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
