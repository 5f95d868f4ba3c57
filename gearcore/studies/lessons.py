"""Lessons: a data file of guided steps through the model, its schema, checker and measures.

A lessons file is YAML (docs/lessons.md has the schema, an example and how to
write one).  The package's own lessons, one per figure of the paper, are in
``gearcore/studies/data/lessons.yaml``; a teacher writes their own without Python and
checks it with ``gearcore lessons --check FILE``.

- `check_text` and `check_file` return every mistake as a `Problem` naming the
  line (1-based) of the value (or key) at fault: YAML syntax, unknown or
  missing keys, wrong types, unknown presets, parameters or signals, values
  out of their ranges, a task whose prediction cannot be decided.
- `load_text`, `load_file` and `default_lessons` return a `Lessons` (a list of
  plain dicts, one per lesson) or raise `LessonsFileError` holding the problems.
- `measure` reads a task's quantity from a `gearcore.Result` (Pearson r, a
  peak, the tooth-to-tooth spread, the number of disturbed mesh periods
  against a reference run), and `judge` says whether a prediction held.
- `error_function_revolution` gives the tooth error function over one pinion
  revolution, for the lessons' drawing of the paper's error-function panels.

Every value is checked here, so the dashboard can trust a `Lessons`.
"""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from ..diagnostics.correlation import pearson
from ..model.mesh import tooth_error
from ..model.params import GearboxParams, PRESETS, preset
from ..model.simulate import pack
from . import paper

__all__ = ["Problem", "LessonsFileError", "Lessons", "check_text", "check_file", "load_text",
           "load_file", "default_lessons", "measure", "measure_label", "judge", "DIRECTIONS",
           "SIGNALS", "MEASURES", "MAX_LESSONS_FILE_BYTES", "error_function_revolution",
           "SCHEMA_VERSION", "pin_params", "change_params"]

SCHEMA_VERSION = 1
#: Largest lessons file read (the dashboard's upload and the checker). [bytes]
MAX_LESSONS_FILE_BYTES = 200_000
#: The signals a lesson can point at or measure (the dashboard's five plots).
SIGNALS = ("Kd", "Da", "Dv", "Kd1", "Ad")
#: Kinds of measure a task reads from the run.
MEASURES = ("pearson", "peak", "spread", "disturbed_periods")
#: The outcomes of a "direction" prediction: the measure after the change against before.
DIRECTIONS = ("higher", "lower", "same")
_ID = re.compile(r"^[A-Za-z0-9_-]{1,40}$")
_SYMBOL = {"Kd": "K_d", "Da": "Δa", "Dv": "Δv", "Kd1": "K_d1", "Ad": "A_d"}
_MAX_TEXT = 4000
_EXP_FLOAT = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+$")


@dataclass(frozen=True)
class Problem:
    """One mistake in a lessons file: its line (1-based) and what is wrong."""

    line: int
    message: str

    def __str__(self):
        return f"line {self.line}: {self.message}"


class LessonsFileError(ValueError):
    """A lessons file that cannot be used; `problems` lists every mistake with its line."""

    def __init__(self, problems, source="lessons file"):
        self.problems = list(problems)
        self.source = source
        first = self.problems[0] if self.problems else Problem(1, "empty")
        more = f" (and {len(self.problems) - 1} more)" if len(self.problems) > 1 else ""
        super().__init__(f"{source}: {first}{more}")


class Lessons(list):
    """The lessons of one file, in order: plain dicts (see docs/lessons.md)."""

    def __init__(self, items, title="", source=""):
        super().__init__(items)
        self.title = title
        self.source = source

    @property
    def ids(self):
        return [lesson["id"] for lesson in self]

    def by_id(self, lesson_id):
        for lesson in self:
            if lesson["id"] == lesson_id:
                return lesson
        raise KeyError(lesson_id)


# ---------------------------------------------------------------------------
# Reading: YAML nodes (they carry their line) checked against the schema
# ---------------------------------------------------------------------------

def _line(node):
    return node.start_mark.line + 1


class _Checker:
    """Walks the YAML node tree, converting values and collecting `Problem`s."""

    def __init__(self):
        self.problems = []
        self._loader = yaml.SafeLoader("")

    def bad(self, node, message):
        self.problems.append(Problem(_line(node), message))
        return None

    def value(self, node):
        """The plain Python value of a node (None if it holds a YAML error).

        A plain (unquoted) scalar such as ``2e9`` or ``1.5E-3`` is a number here: YAML 1.1,
        which PyYAML reads, would take it as text for want of a dot or an exponent sign.
        """
        if (isinstance(node, yaml.ScalarNode) and node.style is None
                and node.tag == "tag:yaml.org,2002:str" and _EXP_FLOAT.match(node.value)):
            return float(node.value)
        try:
            return self._loader.construct_object(node, deep=True)
        except yaml.YAMLError as exc:
            return self.bad(node, f"cannot be read: {exc}")

    # -- mappings ------------------------------------------------------------
    def mapping(self, node, what, required, optional):
        """{key: value node} of a mapping node; unknown, repeated and missing keys named."""
        if not isinstance(node, yaml.MappingNode):
            return self.bad(node, f"{what} must be a mapping of keys to values "
                                  f"({', '.join(required + optional)}).")
        out = {}
        allowed = set(required) | set(optional)
        for knode, vnode in node.value:
            key = knode.value if isinstance(knode, yaml.ScalarNode) else None
            if key is None:
                self.bad(knode, f"a key of {what} must be a word.")
                continue
            if key in out:
                self.bad(knode, f"'{_cut(key)}' appears twice in {what}.")
                continue
            if key not in allowed:
                hint = _close(key, allowed)
                self.bad(knode, f"'{_cut(key)}' is not a key of {what}{hint}; allowed: "
                                f"{', '.join(sorted(allowed))}.")
                continue
            out[key] = vnode
        for key in required:
            if key not in out:
                self.bad(node, f"{what} has no '{key}' (required).")
        return out

    def text(self, node, what, allow_empty=False):
        v = self.value(node) if isinstance(node, yaml.ScalarNode) else None
        if not isinstance(v, str):
            return self.bad(node, f"{what} must be text.")
        if not allow_empty and not v.strip():
            return self.bad(node, f"{what} is empty.")
        if len(v) > _MAX_TEXT:
            return self.bad(node, f"{what} has {len(v)} characters; allowed: at most {_MAX_TEXT}.")
        return " ".join(v.split())

    def number(self, node, what, lo=None, hi=None):
        v = self.value(node) if isinstance(node, yaml.ScalarNode) else None
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            return self.bad(node, f"{what} must be a finite number.")
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            rng = f"{lo} <= {what} <= {hi}" if hi is not None else f"{what} >= {lo}"
            return self.bad(node, f"{what} = {v} is out of range; allowed: {rng}.")
        return float(v)

    def choice(self, node, what, allowed):
        v = self.value(node) if isinstance(node, yaml.ScalarNode) else None
        if v not in allowed:
            shown = _cut(str(v)) if isinstance(node, yaml.ScalarNode) else "this"
            return self.bad(node, f"{what} = '{shown}' is not allowed; allowed: "
                                  f"{', '.join(str(a) for a in allowed)}.")
        return v

    def params(self, node, what, preset_name):
        """Parameter changes: each name and value checked by GearboxParams."""

        m = self.mapping(node, what, [], list(GearboxParams.names()))
        if m is None:
            return None
        out = {}
        for key, vnode in m.items():
            v = self.value(vnode)
            try:
                preset(preset_name or "default", **{key: v})
            except (ValueError, TypeError) as exc:
                self.bad(vnode, f"{what}: {_one_line(exc)}")
                continue
            out[key] = v
        return out


def _one_line(exc):
    return " ".join(str(exc).split())


def _cut(text, n=40):
    text = str(text)
    return text if len(text) <= n else text[:n - 1] + "…"


def _close(key, allowed):
    near = difflib.get_close_matches(str(key), list(allowed), n=1)
    return f" (did you mean '{near[0]}'?)" if near else ""


_TOP = (["lessons"], ["version", "title"])
_LESSON = (["id", "preset", "title", "text", "focus"],
           ["caption", "params", "scenario", "window", "pin", "draw", "links", "notes", "task"])
_TASK = (["question", "measure", "predict"], ["change", "explain"])


def _check_lesson(c, node, seen):
    m = c.mapping(node, "a lesson", *_LESSON)
    if m is None:
        return None
    lesson = {"line": _line(node)}
    if "id" in m:
        v = c.value(m["id"])
        if not isinstance(v, str) or not _ID.match(v):
            c.bad(m["id"], "id must be 1 to 40 letters, digits, '-' or '_' (it goes into the "
                           "page's address).")
        elif v in seen:
            c.bad(m["id"], f"id '{v}' is used by the lesson on line {seen[v]}; ids must differ.")
        else:
            seen[v] = _line(m["id"])
            lesson["id"] = v
    name = None
    if "preset" in m:
        name = c.choice(m["preset"], "preset", list(PRESETS))
        lesson["preset"] = name
    for key in ("title", "text"):
        if key in m:
            lesson[key] = c.text(m[key], key)
    lesson["caption"] = c.text(m["caption"], "caption", allow_empty=True) if "caption" in m else ""
    if "focus" in m:
        lesson["focus"] = c.choice(m["focus"], "focus", SIGNALS)
    lesson["params"] = c.params(m["params"], "params", name) if "params" in m else {}
    if "scenario" in m:
        lesson["scenario"] = c.choice(m["scenario"], "scenario", ["steady", "full"])
    else:
        lesson["scenario"] = PRESETS[name]["scenario"] if name in PRESETS and \
            "scenario" in PRESETS[name] else "steady"
    lesson["window"] = _check_window(c, m["window"]) if "window" in m else None
    lesson["pin"] = _check_pin(c, m["pin"], name) if "pin" in m else None
    lesson["draw"] = _check_draw(c, m["draw"], name) if "draw" in m else None
    lesson["links"] = _check_links(c, m["links"]) if "links" in m else []
    lesson["notes"] = c.text(m["notes"], "notes") if "notes" in m else ""
    for key in ("text", "caption", "notes", "title"):
        if isinstance(lesson.get(key), str) and _looks_like_path(lesson[key]):
            c.bad(m[key], f"{key} names a file path ({_looks_like_path(lesson[key])}); a "
                          "student cannot open it: give a link under 'links' instead.")
    lesson["task"] = _check_task(c, m["task"], name, lesson) if "task" in m else None
    _check_together(c, m, node, lesson)
    return lesson


def _check_together(c, m, node, lesson):
    """Each value was checked alone; here the lesson's, the pin's and the change's together."""
    if lesson.get("preset") is None or lesson["params"] is None:
        return
    try:
        p = lesson_params(lesson)
    except (ValueError, TypeError) as exc:
        c.bad(m.get("params", node), f"params: {_one_line(exc)}")
        return
    task = lesson.get("task") or {}
    change = task.get("change") or {}
    for what, key, changes in (("pin", "pin", (lesson.get("pin") or {}).get("params")),
                               ("change", "task", change.get("params"))):
        if changes:
            try:
                p.copy(**changes)
            except (ValueError, TypeError) as exc:
                c.bad(m[key], f"{what} params with the lesson's: {_one_line(exc)}")


_PATH = re.compile(r"(?<![\w/.:])((?:[\w-]+/)+[\w-]+\.(?:md|py|yaml|yml|json|toml|txt|csv|png))\b")


def _looks_like_path(text):
    m = _PATH.search(text)
    return m.group(1) if m else ""


def _check_window(c, node):
    m = c.mapping(node, "window", ["from", "to", "unit"], [])
    if m is None or len(m) < 3:
        return None
    t0, t1 = c.number(m["from"], "window from"), c.number(m["to"], "window to")
    unit = c.choice(m["unit"], "window unit", ["T", "ms"])
    if t0 is not None and t1 is not None and not t0 < t1:
        return c.bad(m["to"], f"window to = {t1} must be larger than from = {t0}.")
    return (t0, t1, unit) if None not in (t0, t1, unit) else None


def _check_pin(c, node, preset_name):
    m = c.mapping(node, "pin", ["label", "params"], [])
    if m is None or len(m) < 2:
        return None
    return {"label": c.text(m["label"], "pin label"),
            "params": c.params(m["params"], "pin params", preset_name)}


def _check_draw(c, node, preset_name):
    m = c.mapping(node, "draw", ["kind"], ["vary"])
    if m is None or "kind" not in m:
        return None
    out = {"kind": c.choice(m["kind"], "draw kind", ["error_function"]), "vary": None}
    if "vary" in m:
        vm = c.mapping(m["vary"], "vary", ["param", "values"], [])
        if vm and len(vm) == 2:
            par = c.choice(vm["param"], "vary param", ["r", "e1_um", "a_e", "seed"])
            vals = []
            if not isinstance(vm["values"], yaml.SequenceNode) or not 1 <= len(vm["values"].value) <= 4:
                c.bad(vm["values"], "vary values must be a list of 1 to 4 numbers.")
            else:
                for vn in vm["values"].value:
                    if par is not None and c.params(_single(vn, par), "vary values",
                                                    preset_name) is not None:
                        vals.append(c.value(vn))
            out["vary"] = {"param": par, "values": vals}
    return out


def _single(vnode, key):
    """A one-entry mapping node {key: vnode} (to check a value as a parameter)."""
    k = yaml.ScalarNode("tag:yaml.org,2002:str", key, vnode.start_mark, vnode.end_mark)
    return yaml.MappingNode("tag:yaml.org,2002:map", [(k, vnode)], vnode.start_mark, vnode.end_mark)


def _check_links(c, node):
    if not isinstance(node, yaml.SequenceNode):
        return c.bad(node, "links must be a list of {label, url}.") or []
    out = []
    for item in node.value:
        m = c.mapping(item, "a link", ["label", "url"], [])
        if not m or len(m) < 2:
            continue
        url = c.text(m["url"], "url")
        if url is not None and not re.match(r"^https?://[^\s<>\"']+$", url):
            c.bad(m["url"], "url must start with http:// or https:// (a link, not a file path).")
            continue
        out.append({"label": c.text(m["label"], "link label"), "url": url})
    return out


def _check_measure(c, node):
    m = c.mapping(node, "measure", ["kind"],
                  ["a", "b", "signal", "abs", "period", "of", "threshold"])
    if m is None or "kind" not in m:
        return None
    kind = c.choice(m["kind"], "measure kind", MEASURES)
    need = {"pearson": ["a", "b"], "peak": ["signal"], "spread": ["signal"],
            "disturbed_periods": ["signal"]}.get(kind, [])
    allowed = {"pearson": {"a", "b", "abs", "period"}, "peak": {"signal", "of", "period"},
               "spread": {"signal"}, "disturbed_periods": {"signal", "threshold"}}.get(kind, set())
    out = {"kind": kind}
    for key in need:
        if key not in m:
            c.bad(node, f"a {kind} measure needs '{key}'.")
    for key, vnode in m.items():
        if key == "kind" or kind is None:
            continue
        if key not in allowed:
            c.bad(vnode, f"'{key}' does not apply to a {kind} measure; allowed: "
                         f"{', '.join(sorted(allowed))}.")
        elif key in ("a", "b", "signal"):
            out[key] = c.choice(vnode, key, SIGNALS)
        elif key == "abs":
            v = c.value(vnode)
            out[key] = v if isinstance(v, bool) else c.bad(vnode, "abs must be true or false.")
        elif key == "period":
            v = c.value(vnode)
            out[key] = v if v in (1, 2, 3, 4) and not isinstance(v, bool) else \
                c.bad(vnode, "period must be 1, 2, 3 or 4 (an operating period of the full run).")
        elif key == "of":
            out[key] = c.choice(vnode, "of", ["max", "min", "ptp"])
        elif key == "threshold":
            out[key] = c.number(vnode, "threshold", 0.0, 10.0)
    out.setdefault("abs", False)
    out.setdefault("of", "max")
    out.setdefault("threshold", 0.1)
    return out


def _check_task(c, node, preset_name, lesson):
    m = c.mapping(node, "task", *_TASK)
    if m is None:
        return None
    task = {"question": c.text(m["question"], "question") if "question" in m else None,
            "explain": c.text(m["explain"], "explain") if "explain" in m else "",
            "measure": _check_measure(c, m["measure"]) if "measure" in m else None,
            "change": None}
    if "change" in m:
        cm = c.mapping(m["change"], "change", ["params"], ["by", "text"])
        if cm:
            task["change"] = {
                "params": c.params(cm["params"], "change params", preset_name) if "params" in cm
                else None,
                "by": c.choice(cm["by"], "change by", ["button", "student"]) if "by" in cm
                else "button",
                "text": c.text(cm["text"], "change text") if "text" in cm else ""}
            if isinstance(cm.get("params"), yaml.MappingNode) and not cm["params"].value:
                c.bad(cm["params"], "change params is empty: name at least one parameter.")
    meas = task["measure"]
    if meas and meas.get("kind") == "disturbed_periods" and lesson.get("pin") is None:
        c.bad(m["measure"], "a disturbed_periods measure counts the periods that depart from "
                            "the pinned reference run: give the lesson a 'pin'.")
    if meas and "period" in meas and lesson.get("scenario") != "full":
        c.bad(m["measure"], "measure period applies to the full run; this lesson's scenario "
                            "is steady.")
    if "predict" in m:
        task["predict"] = _check_predict(c, m["predict"], task["change"] is not None)
    return task


def _check_predict(c, node, has_change):
    m = c.mapping(node, "predict", ["kind", "choices"], ["tolerance"])
    if m is None or "kind" not in m:
        return None
    kind = c.choice(m["kind"], "predict kind", ["direction", "range"])
    out = {"kind": kind, "tolerance": 0.0, "choices": []}
    if kind == "direction" and not has_change:
        c.bad(m["kind"], "a direction prediction compares the run before and after a change: "
                         "give the task a 'change'.")
    if "tolerance" in m:
        if kind != "direction":
            c.bad(m["tolerance"], "tolerance applies to a direction prediction only.")
        else:
            out["tolerance"] = c.number(m["tolerance"], "tolerance", 0.0)
    ch = m.get("choices")
    if ch is None or kind is None:
        return out
    if kind == "direction":
        cm = c.mapping(ch, "direction choices", [], list(DIRECTIONS))
        if cm is not None:
            if len(cm) < 2:
                c.bad(ch, "give at least two of the choices higher, lower, same.")
            for key in DIRECTIONS:
                if key in cm:
                    out["choices"].append({"key": key, "label": c.text(cm[key], key)})
    else:
        if not isinstance(ch, yaml.SequenceNode) or not 2 <= len(ch.value) <= 6:
            c.bad(ch, "range choices must be a list of 2 to 6 {label, min, max}.")
            return out
        for k, item in enumerate(ch.value):
            im = c.mapping(item, "a range choice", ["label"], ["min", "max"])
            if im is None:
                continue
            lo = c.number(im["min"], "min") if "min" in im else -math.inf
            hi = c.number(im["max"], "max") if "max" in im else math.inf
            if lo is not None and hi is not None and not lo < hi:
                c.bad(item, f"min = {lo} must be smaller than max = {hi}.")
            out["choices"].append({"key": str(k), "label": c.text(im["label"], "label")
                                   if "label" in im else "", "min": lo, "max": hi})
        if len(ch.value) >= 2:
            _check_ranges_cover(c, ch, out["choices"])
    return out


def _check_ranges_cover(c, node, choices):
    ok = [(ch["min"], ch["max"]) for ch in choices if ch["min"] is not None and ch["max"] is not None]
    ok.sort()
    for (a0, a1), (b0, b1) in zip(ok, ok[1:]):
        if b0 < a1:
            c.bad(node, f"the ranges [{a0:g}, {a1:g}] and [{b0:g}, {b1:g}] overlap: each value "
                        "must fall in one choice only.")


def check_text(text, source="lessons file"):
    """Every mistake of a lessons file's text, as `Problem`s sorted by line ([] if none)."""
    return _parse(text)[1]


def _parse(text):
    c = _Checker()
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as exc:
            line = text[:exc.start].count(b"\n") + 1
            return None, [Problem(line, "the file is not UTF-8 text.")]
    if len(text.encode("utf-8")) > MAX_LESSONS_FILE_BYTES:
        return None, [Problem(1, f"the file has {len(text.encode('utf-8'))} bytes; allowed: at "
                                 f"most {MAX_LESSONS_FILE_BYTES}.")]
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else 1
        return None, [Problem(line, f"not valid YAML: {exc.problem or exc}")]
    except yaml.YAMLError as exc:
        return None, [Problem(1, f"not valid YAML: {_one_line(exc)}")]
    if root is None:
        return None, [Problem(1, "the file is empty; it must hold 'lessons:', a list of lessons.")]
    top = c.mapping(root, "the file", *_TOP)
    lessons, title = [], ""
    if top is not None:
        if "version" in top:
            v = c.value(top["version"])
            if v != SCHEMA_VERSION or isinstance(v, bool):
                c.bad(top["version"], f"version = {_cut(v)} is not known; allowed: "
                                      f"{SCHEMA_VERSION}.")
        if "title" in top:
            title = c.text(top["title"], "title") or ""
        node = top.get("lessons")
        if node is not None:
            if not isinstance(node, yaml.SequenceNode) or not node.value:
                c.bad(node, "lessons must be a list of at least one lesson.")
            elif len(node.value) > 100:
                c.bad(node, f"lessons holds {len(node.value)} lessons; allowed: at most 100.")
            else:
                seen = {}
                for item in node.value:
                    lesson = _check_lesson(c, item, seen)
                    if lesson is not None:
                        lessons.append(lesson)
    problems = sorted(set(c.problems), key=lambda p: (p.line, p.message))
    return Lessons(lessons, title=title), problems


def check_file(path):
    """`check_text` of a file (read at most MAX_LESSONS_FILE_BYTES + 1 bytes)."""
    with open(path, "rb") as fh:
        data = fh.read(MAX_LESSONS_FILE_BYTES + 1)
    return check_text(data, str(path))


def load_text(text, source="lessons file"):
    """The `Lessons` of a file's text; `LessonsFileError` naming each mistake's line."""
    lessons, problems = _parse(text)
    if problems:
        raise LessonsFileError(problems, source)
    lessons.source = source
    return lessons


def load_file(path):
    """The `Lessons` of a file (see `load_text`)."""
    with open(path, "rb") as fh:
        data = fh.read(MAX_LESSONS_FILE_BYTES + 1)
    return load_text(data, Path(path).name)


_DEFAULT = None


def default_lessons():
    """The package's own lessons (gearcore/studies/data/lessons.yaml): one per figure of the paper."""
    global _DEFAULT
    if _DEFAULT is None:
        text = resources.files(__package__).joinpath("data/lessons.yaml").read_text("utf-8")
        _DEFAULT = load_text(text, "gearcore lessons")
    return _DEFAULT


# ---------------------------------------------------------------------------
# What a lesson asks for: its parameters, its pinned run
# ---------------------------------------------------------------------------

def lesson_params(lesson):
    """The GearboxParams a lesson loads: its preset with its own changes."""

    return preset(lesson["preset"], **lesson["params"])


def change_params(lesson, params):
    """The parameters after a task's change, applied to `params` (GearboxParams)."""
    return params.copy(**lesson["task"]["change"]["params"])


def pin_params(lesson, A=None):
    """The parameters of a lesson's pinned run: the lesson's with the pin's changes, and
    the lesson run's constant A (so that A_d and K_d1 compare), or None without a pin."""
    if lesson.get("pin") is None:
        return None
    changes = dict(lesson["pin"]["params"])
    if A is not None and "A" not in changes:
        changes["A"] = float(A)
    return lesson_params(lesson).copy(**changes)


# ---------------------------------------------------------------------------
# Measures a task reads from a run, and the verdict on a prediction
# ---------------------------------------------------------------------------

def measure_label(spec):
    """'r(K_d, Δa) in period 4', 'peak K_d', ...: what a measure is, in words."""
    kind = spec["kind"]
    where = f" in period {spec['period']}" if spec.get("period") else ""
    if kind == "pearson":
        bars = ("|", "|") if spec.get("abs") else ("", "")
        return f"{bars[0]}r({_SYMBOL[spec['a']]}, {_SYMBOL[spec['b']]}){bars[1]}{where}"
    if kind == "peak":
        word = {"max": "largest", "min": "smallest", "ptp": "peak-to-peak"}[spec["of"]]
        return f"{word} {_SYMBOL[spec['signal']]}{where}"
    if kind == "spread":
        return f"tooth-to-tooth spread of {_SYMBOL[spec['signal']]}"
    return (f"mesh periods of {_SYMBOL[spec['signal']]} off the pinned run by more than "
            f"{spec['threshold']:g} of its swing")


def _select(result, spec):
    return result.select(period=spec["period"]) if spec.get("period") else result


def measure(spec, result, reference=None):
    """The quantity a task reads from `result` (a gearcore.Result). [-]

    pearson
        Pearson r of signals a and b (|r| with ``abs``), over operating period
        ``period`` of a full run, else the whole record (`gearcore.diagnostics.correlation.pearson`).
    peak
        The largest (``of: max``), smallest or peak-to-peak value of ``signal``.
    spread
        `gearcore.studies.paper.tooth_spread`: the signal's scatter about its average mesh period.
    disturbed_periods
        The number of mesh periods in which ``signal`` departs from the `reference`
        run (the pinned one) by more than ``threshold`` times the reference's
        peak-to-peak value: counted over the whole record when the parameters have
        no local fault, else around one pass of the faulty tooth
        (`gearcore.studies.paper.fault_extent`, the measure docs/paper.md uses).
    """

    kind = spec["kind"]
    if kind == "pearson":
        r = _select(result, spec)
        v = pearson(r[spec["a"]], r[spec["b"]])
        return abs(v) if spec.get("abs") else v
    if kind == "peak":
        y = np.asarray(_select(result, spec)[spec["signal"]], dtype=float)
        y = y[np.isfinite(y)]
        return float({"max": np.max, "min": np.min, "ptp": np.ptp}[spec["of"]](y))
    if kind == "spread":
        return paper.tooth_spread(result, spec["signal"])
    if kind == "disturbed_periods":
        if reference is None:
            raise ValueError("disturbed_periods needs the pinned reference run; none is pinned.")
        faults = [f for f in result.params.faults if "tooth" in f]
        if faults:
            try:
                return float(paper.fault_extent(result, reference, spec["signal"],
                                                tooth=int(faults[0]["tooth"]),
                                                threshold=spec["threshold"]))
            except ValueError:
                pass  # no complete pass of the tooth in the record: count them all
        dev, _ = paper.tooth_map(result, reference, spec["signal"])
        return float(np.sum(dev > spec["threshold"]))
    raise ValueError(f"measure kind = {kind!r}; allowed: {', '.join(MEASURES)}.")


def judge(predict, choice, after, before=None):
    """Did the prediction `choice` (a choice's key) hold? (held, outcome key)

    direction: the outcome is ``same`` when |after - before| <= tolerance, else
    ``higher`` or ``lower``.  range: the outcome is the choice whose [min, max)
    holds `after` (None if none does).
    """
    if predict["kind"] == "direction":
        if before is None:
            raise ValueError("a direction prediction needs the value before the change.")
        d = after - before
        outcome = "same" if abs(d) <= predict["tolerance"] else ("higher" if d > 0 else "lower")
        keys = [ch["key"] for ch in predict["choices"]]
        if outcome == "same" and "same" not in keys:
            outcome = "higher" if d >= 0 else "lower"  # no 'same' choice: the sign decides
        return choice == outcome, outcome
    outcome = None
    for ch in predict["choices"]:
        if ch["min"] <= after < ch["max"]:
            outcome = ch["key"]
            break
    return choice == outcome, outcome


# ---------------------------------------------------------------------------
# The drawing of the paper's error-function panels
# ---------------------------------------------------------------------------

def error_function_revolution(params, n=48, first_tooth=0):
    """The tooth error function E_r over one pinion revolution, as the run meets it.

    Tooth pair i (i = first_tooth, first_tooth + 1, ... modulo z1) is in mesh during mesh
    period k = 0 .. z1-1; E_r(tau, i) = e_i * shape(tau; a_e) minus any pit (docs/model.md 6, 8;
    `gearcore.model.mesh.tooth_error`).

    Returns
    -------
    x : ndarray
        Time in mesh periods from the start of the revolution, k + tau. [T]
    er : ndarray
        E_r. [µm]
    teeth : ndarray
        The tooth pair in mesh at each x.
    """

    _, e, _, pits = pack(params, "steady")
    z1 = int(params.z1)
    tau = (np.arange(n) + 0.5) / n
    xs, ers, teeth = [], [], []
    for k in range(z1):
        i = (first_tooth + k) % z1
        xs.append(k + tau)
        ers.append([tooth_error(float(t), i, e, params.a_e, pits) for t in tau])
        teeth.append(np.full(n, i))
    return np.concatenate(xs), np.concatenate(ers) * 1e6, np.concatenate(teeth)
