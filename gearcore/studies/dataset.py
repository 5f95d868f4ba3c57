"""A labelled synthetic fault dataset for training fault classifiers.

A JSON spec says how many examples to draw and from what: operating points,
fault kinds with their weights, severities, teeth and measurement noise.  For
every example the model runs in steady operation, the measured-like housing
signal is built, its synchronous average is taken, and the average (noisy and
clean), the condition indicators and the labels are written as one row of
``DIR/dataset.parquet``.  The spec is copied to ``DIR/spec.json``.

Example i is drawn from ``numpy.random.default_rng([spec seed, i])``, so it
does not depend on how many examples there are, on the order they run in or
on the machine they run on; a run cut short resumes where it stopped (the
sweep machinery of `gearcore.studies.sweep` is used, local pool or Dask).

Spec (all keys optional except "examples"; docs/diagnostics.md has the full
schema)::

    {
      "examples": 200,                       number of rows
      "seed": 0,                             spec seed
      "base": "default",                     preset name or {name: value}
      "operating": {"load_factor": {"uniform": [0.5, 1.0]}},
      "faults": {"healthy": 1, "stiffness": 1, "broken": 0.5, "pitting": 1},
      "stiffness": {"factor": {"uniform": [0.05, 0.7]}},
      "pitting": {"depth_um": {"uniform": [2, 15]}, "start": {"uniform": [0.05, 0.5]},
                  "width": {"uniform": [0.1, 0.4]}},
      "tooth": "random",                     or a tooth number
      "noise": {"snr_db": {"uniform": [0, 30]}, "random_level": 0.2},
      "revolutions": 8,                      revolutions summed
      "samples_per_rev": 1024,               length of the stored averages
      "shaft": "pinion"
    }

A value is a number (fixed) or a draw: {"uniform": [lo, hi]},
{"loguniform": [lo, hi]}, {"choice": [v1, v2, ...]} or {"integers": [lo, hi]}
(hi included).
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from pathlib import Path

import numpy as np

from ..diagnostics.indicators import INDICATORS, condition_indicators, run_length
from ..diagnostics.signals import DEFAULT_TONES, Housing, measure
from ..diagnostics.tsa import average
from ..model.params import GearboxParams, _short, json_loads, preset, read_text_file
from ..model.simulate import SimulationError, simulate
from .sweep import run_points
from .table import (concat_tables, existing_tables, order_rows, param_type, parts_dir,
                    pyarrow_modules, remove_parts, write_atomic, write_part)

__all__ = ["DEFAULT_SPEC", "FAULT_LABELS", "load_spec", "draw_example", "evaluate_example",
           "dataset", "dataset_columns"]

#: Fault labels, in the order their weights are read.
FAULT_LABELS = ("healthy", "stiffness", "broken", "pitting")

#: Defaults of every spec key.
DEFAULT_SPEC = {
    "examples": 100,
    "seed": 0,
    "base": "default",
    "operating": {"load_factor": {"uniform": [0.5, 1.0]}},
    "faults": {"healthy": 1.0, "stiffness": 1.0, "broken": 0.5, "pitting": 1.0},
    "stiffness": {"factor": {"uniform": [0.05, 0.7]}},
    "pitting": {"depth_um": {"uniform": [2.0, 15.0]}, "start": {"uniform": [0.05, 0.5]},
                "width": {"uniform": [0.1, 0.4]}},
    "tooth": "random",
    "noise": {"snr_db": {"uniform": [0.0, 30.0]}, "random_level": 0.2},
    "revolutions": 8,
    "samples_per_rev": 1024,
    "shaft": "pinion",
}

_DRAWS = ("uniform", "loguniform", "choice", "integers")


def _check_value(where, v):
    if isinstance(v, dict):
        if len(v) != 1 or next(iter(v)) not in _DRAWS:
            raise ValueError(f"Spec '{where}' = {_short(v)}; allowed: a number or one of "
                             f"{{'uniform': [lo, hi]}}, {{'loguniform': [lo, hi]}}, "
                             f"{{'choice': [...]}}, {{'integers': [lo, hi]}}.")
        kind, arg = next(iter(v.items()))
        if kind == "choice":
            if not isinstance(arg, list) or not arg:
                raise ValueError(f"Spec '{where}': 'choice' needs a non-empty list.")
        else:
            if not (isinstance(arg, list) and len(arg) == 2 and all(
                    isinstance(a, (int, float)) and math.isfinite(a) for a in arg) and arg[0] <= arg[1]):
                raise ValueError(f"Spec '{where}': '{kind}' needs [lo, hi] with lo <= hi.")
            if kind == "loguniform" and arg[0] <= 0:
                raise ValueError(f"Spec '{where}': 'loguniform' needs 0 < lo.")


#: Largest spec accepted (a real one is a few hundred bytes). [bytes]
MAX_SPEC_BYTES = 1_000_000
#: Examples one dataset may hold.
MAX_EXAMPLES = 1_000_000
#: Length of the stored averages at most (a revolution of 150 teeth at 2048 samples per
#: mesh is about 300,000 samples).
MAX_SAMPLES_PER_REV = 65_536
#: Revolutions summed per example at most.
MAX_DATASET_REVOLUTIONS = 1_000
#: Deepest nesting of a spec (an object of objects of draws of lists: 4).
MAX_SPEC_DEPTH = 8


def _depth(v, limit, d=0):
    """Raise ValueError if `v` nests deeper than `limit` (iteratively: no recursion limit)."""
    stack = [(v, 0)]
    while stack:
        x, d = stack.pop()
        if d > limit:
            raise ValueError(f"The spec is nested too deeply (more than {limit} levels); "
                             "allowed: an object of the keys in docs/diagnostics.md.")
        if isinstance(x, dict):
            stack.extend((y, d + 1) for y in x.values())
        elif isinstance(x, list):
            stack.extend((y, d + 1) for y in x)


def load_spec(spec):
    """A complete, checked spec from a dict, JSON text or a JSON file path."""
    if isinstance(spec, Path) or (isinstance(spec, str) and not spec.lstrip().startswith("{")):
        spec = read_text_file(spec, MAX_SPEC_BYTES, f"Spec file {str(spec)!r}")
    if isinstance(spec, str):
        if len(spec) > MAX_SPEC_BYTES:
            raise ValueError(f"The spec is {len(spec)} characters; allowed: at most "
                             f"{MAX_SPEC_BYTES}.")
        try:
            spec = json_loads(spec)
        except json.JSONDecodeError as exc:
            raise ValueError(f"Spec is not valid JSON: {exc.msg} at line {exc.lineno}.") from None
        except RecursionError:
            raise ValueError("The spec is nested too deeply; allowed: an object of the keys in "
                             "docs/diagnostics.md.") from None
    if not isinstance(spec, dict):
        raise ValueError("The spec must be a JSON object.")
    _depth(spec, MAX_SPEC_DEPTH)
    for key in ("operating", "stiffness", "pitting", "noise", "faults"):
        if key in spec and not isinstance(spec[key], dict):
            raise ValueError(f"Spec '{key}' = {_short(spec[key])}; allowed: a JSON object "
                             f"(default {json.dumps(DEFAULT_SPEC[key])}).")
    unknown = set(spec) - set(DEFAULT_SPEC)
    if unknown:
        raise ValueError(f"Unknown spec key {_short(sorted(unknown)[0])}; allowed: {', '.join(DEFAULT_SPEC)}.")
    full = copy.deepcopy(DEFAULT_SPEC)
    full.update(copy.deepcopy(spec))
    n = full["examples"]
    if not (isinstance(n, int) and not isinstance(n, bool) and 1 <= n <= MAX_EXAMPLES):
        raise ValueError(f"Spec 'examples' = {_short(n)}; allowed: an integer from 1 to "
                         f"{MAX_EXAMPLES:,}.")
    if not (isinstance(full["seed"], int) and not isinstance(full["seed"], bool)
            and 0 <= full["seed"] < 2**63):
        raise ValueError(f"Spec 'seed' = {_short(full['seed'])}; allowed: an integer from 0 to "
                         "2**63 - 1.")
    w = full["faults"]
    if not isinstance(w, dict) or set(w) - set(FAULT_LABELS) or not w:
        raise ValueError(f"Spec 'faults' = {_short(w)}; allowed: weights for {', '.join(FAULT_LABELS)}.")
    if any(not (isinstance(v, (int, float)) and v >= 0) for v in w.values()) or sum(w.values()) <= 0:
        raise ValueError("Spec 'faults': weights must be >= 0 with a positive sum.")
    base = _base_values(full["base"])
    for name, v in full["operating"].items():
        if name not in GearboxParams.names() or name in ("faults", "seed"):
            raise ValueError(f"Spec 'operating' names {_short(name)}; allowed: a parameter name other "
                             "than faults and seed.")
        _check_value(f"operating.{name}", v)
    for kind, keys in (("stiffness", ("factor",)), ("pitting", ("depth_um", "start", "width"))):
        for k, v in full[kind].items():
            if k not in keys:
                raise ValueError(f"Spec '{kind}' key {_short(k)}; allowed: {', '.join(keys)}.")
            _check_value(f"{kind}.{k}", v)
    for k, v in full["noise"].items():
        if k not in ("snr_db", "random_level"):
            raise ValueError(f"Spec 'noise' key {_short(k)}; allowed: snr_db, random_level.")
        if v is not None:
            _check_value(f"noise.{k}", v)
    t = full["tooth"]
    z1 = base["z1"]
    if not (t == "random" or (isinstance(t, int) and 0 <= t < z1)):
        raise ValueError(f"Spec 'tooth' = {_short(t)}; allowed: 'random' or 0..{z1 - 1}.")
    revs = full["revolutions"]
    if not (isinstance(revs, int) and not isinstance(revs, bool)
            and 1 <= revs <= MAX_DATASET_REVOLUTIONS):
        raise ValueError(f"Spec 'revolutions' = {_short(revs)}; allowed: an integer from 1 to "
                         f"{MAX_DATASET_REVOLUTIONS}.")
    spr = full["samples_per_rev"]
    if not (isinstance(spr, int) and not isinstance(spr, bool) and 16 <= spr <= MAX_SAMPLES_PER_REV):
        raise ValueError(f"Spec 'samples_per_rev' = {_short(spr)}; allowed: an integer from 16 "
                         f"to {MAX_SAMPLES_PER_REV}.")
    if full["shaft"] not in ("pinion", "wheel"):
        raise ValueError(f"Spec 'shaft' = {_short(full['shaft'])}; allowed: pinion, wheel.")
    return full


def _base_values(base):
    if isinstance(base, str):
        return preset(base).to_dict()
    if isinstance(base, dict):
        return GearboxParams.from_dict(base).to_dict()
    raise ValueError("Spec 'base' must be a preset name or an object of parameters.")


def _draw(rng, v):
    if not isinstance(v, dict):
        return v
    kind, arg = next(iter(v.items()))
    if kind == "uniform":
        return float(rng.uniform(arg[0], arg[1]))
    if kind == "loguniform":
        return float(math.exp(rng.uniform(math.log(arg[0]), math.log(arg[1]))))
    if kind == "integers":
        return int(rng.integers(int(arg[0]), int(arg[1]) + 1))
    return arg[int(rng.integers(len(arg)))]


def draw_example(spec, i):
    """Labels, parameters and signal settings of example `i` of a checked spec."""
    rng = np.random.default_rng([spec["seed"], i])
    values = _base_values(spec["base"])
    for name, v in spec["operating"].items():
        values[name] = _draw(rng, v)
    labels = list(spec["faults"])
    w = np.array([spec["faults"][k] for k in labels], dtype=float)
    label = labels[int(rng.choice(len(labels), p=w / w.sum()))]
    z1 = values["z1"]
    tooth = int(rng.integers(z1)) if spec["tooth"] == "random" else int(spec["tooth"])
    info = {"label": label, "fault_tooth": -1, "stiffness_factor": 1.0, "pit_depth_um": 0.0,
            "pit_start": None, "pit_end": None}
    if label == "stiffness":
        f = float(_draw(rng, spec["stiffness"].get("factor", DEFAULT_SPEC["stiffness"]["factor"])))
        values["faults"] = [{"kind": "stiffness", "tooth": tooth, "factor": f}]
        info.update(fault_tooth=tooth, stiffness_factor=f)
    elif label == "broken":
        values["faults"] = [{"kind": "broken", "tooth": tooth}]
        info.update(fault_tooth=tooth, stiffness_factor=0.0)
    elif label == "pitting":
        pit = {**DEFAULT_SPEC["pitting"], **spec["pitting"]}
        d = float(_draw(rng, pit["depth_um"]))
        s0 = float(_draw(rng, pit["start"]))
        s1 = min(1.0, s0 + float(_draw(rng, pit["width"])))
        values["faults"] = [{"kind": "pitting", "tooth": tooth, "depth_um": d, "start": s0, "end": s1}]
        info.update(fault_tooth=tooth, pit_depth_um=d, pit_start=s0, pit_end=s1)
    else:
        values["faults"] = []
    noise = {**DEFAULT_SPEC["noise"], **spec["noise"]}
    snr = None if noise["snr_db"] is None else float(_draw(rng, noise["snr_db"]))
    rl = float(_draw(rng, noise["random_level"])) if noise["random_level"] is not None else 0.0
    noise_seed = int(rng.integers(2 ** 31))
    values["seed"] = noise_seed
    p = GearboxParams.from_dict(values)
    values["show_mesh"] = max(values["show_mesh"], run_length(p, spec["revolutions"], spec["shaft"]))
    info.update(snr_db=snr, random_level=rl, noise_seed=noise_seed)
    return values, info


def dataset_columns(spec):
    """(name, kind) of every column of the dataset table, in order."""
    cols = [("example", "int"), ("example_id", "str"), ("label", "str"), ("fault_tooth", "int"),
            ("stiffness_factor", "float"), ("pit_depth_um", "float"), ("pit_start", "float"),
            ("pit_end", "float")]
    cols += [(n, "param") for n in spec["operating"]]
    cols += [("snr_db", "float"), ("random_level", "float"), ("noise_seed", "int"),
             ("N", "float"), ("f_mesh", "float"), ("n_op_rpm", "float"), ("status", "str")]
    cols += [(n, "float") for n in INDICATORS]
    cols += [("tsa", "list"), ("tsa_clean", "list"), ("params", "str")]
    return cols


def _resample(x, M):
    """Band-limited resampling of one periodic revolution to M samples (FFT)."""
    X = np.fft.rfft(x)
    n = M // 2 + 1
    Y = np.zeros(n, dtype=complex)
    k = min(n, X.size)
    Y[:k] = X[:k]
    if M % 2 == 0 and k == n and x.size > M:
        Y[-1] = Y[-1].real  # the new Nyquist bin of a real signal
    return np.fft.irfft(Y, n=M) * (M / x.size)


def evaluate_example(values, common):
    """Run one example: (metrics dict, status), the function `dataset` runs for each row.

    `common` holds ``shaft``, ``revolutions``, ``samples_per_rev`` and ``max_seconds``.
    """
    params = {k: v for k, v in values.items() if not k.startswith("_")}
    out = {"N": math.nan, "f_mesh": math.nan, "n_op_rpm": math.nan, "tsa": None, "tsa_clean": None}
    try:
        r = simulate(params, "steady", max_seconds=common["max_seconds"])
        m = measure(r, housing=Housing(), tones=DEFAULT_TONES, random_level=values["_random_level"],
                    snr_db=values["_snr_db"], seed=params["seed"], tach_shaft="pinion")
        a = average(m, common["shaft"], common["revolutions"])
        c = average(m, common["shaft"], common["revolutions"], signal="sync")
    except ValueError as exc:
        return out, f"bad input: {exc}"
    except SimulationError as exc:
        return out, f"solver: {exc}"
    out.update(N=r.meta["N"], f_mesh=r.meta["f_mesh"], n_op_rpm=r.meta["n_op_rpm"])
    out.update(condition_indicators(a.x, a.teeth))
    M = common["samples_per_rev"]
    out["tsa"] = _resample(a.x, M).astype(np.float32)
    out["tsa_clean"] = _resample(c.x, M).astype(np.float32)
    return out, "ok"


def _table(rows, spec, infos, values_by_index):
    pa, _ = pyarrow_modules()

    cols = dataset_columns(spec)
    data = {n: [] for n, _ in cols}
    for row in rows:
        i = row["index"]
        info, values, mtr = infos[i], values_by_index[i], row["metrics"]
        data["example"].append(i)
        data["example_id"].append(row["point_id"])
        for k in ("label", "fault_tooth", "stiffness_factor", "pit_depth_um", "pit_start",
                  "pit_end", "snr_db", "random_level", "noise_seed"):
            data[k].append(info[k])
        for n in spec["operating"]:
            data[n].append(values[n])
        for k in ("N", "f_mesh", "n_op_rpm"):
            data[k].append(float(mtr.get(k, math.nan)))
        data["status"].append(row["status"])
        for n in INDICATORS:
            data[n].append(float(mtr.get(n, math.nan)))
        data["tsa"].append(None if mtr.get("tsa") is None else mtr["tsa"].tolist())
        data["tsa_clean"].append(None if mtr.get("tsa_clean") is None else mtr["tsa_clean"].tolist())
        data["params"].append(json.dumps({k: v for k, v in values.items() if not k.startswith("_")},
                                         sort_keys=True))
    kinds = {"int": pa.int64(), "str": pa.string(), "float": pa.float64(),
             "list": pa.list_(pa.float32())}
    fields = [pa.field(n, param_type(n) if kind == "param" else kinds[kind]) for n, kind in cols]
    return pa.table(data, schema=pa.schema(fields))


def dataset(spec, out_dir, *, workers=None, dask=None, start_method=None, resume=True,
            progress=True, max_seconds=60.0):
    """Draw and write the dataset of `spec` to ``out_dir/dataset.parquet``.

    Parameters
    ----------
    spec : dict, str or Path
        The spec (see the module notes), as a dict, JSON text or a file path.
    out_dir : str or Path
        Folder to write; created if missing.
    workers, dask, start_method, progress, max_seconds
        As for `gearcore.studies.sweep.sweep`.
    resume : bool
        Keep examples already written (False: draw everything again).

    Returns
    -------
    pyarrow.Table
        The dataset, one row per example, in example order.
    """
    spec = load_spec(spec)
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ValueError(f"Parameter 'out_dir' = {str(out_dir)!r} is a file; allowed: a folder "
                         "(new or existing).")
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "spec.json").write_text(json.dumps(spec, indent=2) + "\n")
    out = out_dir / "dataset.parquet"
    infos, values_by_index, ids, todo_all = {}, {}, [], []
    for i in range(spec["examples"]):
        values, info = draw_example(spec, i)
        infos[i], values_by_index[i] = info, values
        key = json.dumps({"values": values, "info": info, "spec": {
            k: spec[k] for k in ("revolutions", "samples_per_rev", "shaft")}}, sort_keys=True,
            default=str)
        pid = hashlib.sha1(key.encode()).hexdigest()[:16]
        ids.append(pid)
        task = {**values, "_snr_db": info["snr_db"], "_random_level": info["random_level"]}
        todo_all.append((i, pid, task))
    previous = concat_tables(existing_tables(out)) if resume else None
    done = set() if previous is None else set(previous.column("example_id").to_pylist())
    todo = [t for t in todo_all if t[1] not in done]
    common = {"shaft": spec["shaft"], "revolutions": spec["revolutions"],
              "samples_per_rev": spec["samples_per_rev"], "max_seconds": max_seconds}
    parts_dir(out).mkdir(parents=True, exist_ok=True)
    new = []

    def on_done(rows):
        t = _table(rows, spec, infos, values_by_index)
        new.append(t)
        write_part(t, out)

    run_points(todo, evaluate_example, common, workers=workers, dask=dask, start_method=start_method,
               on_done=on_done, progress=progress, label="dataset")
    merged = concat_tables(([] if previous is None else [previous]) + new)
    if merged is None:
        merged = _table([], spec, infos, values_by_index)
    merged, n = order_rows(merged, ids, id_column="example_id")
    merged = merged.slice(0, n)
    write_atomic(merged, out)
    remove_parts(out)
    return merged
