"""Sweeps: grids over parameters and Monte Carlo over seeds, on one machine or a cluster.

``sweep(grid={"e1_um": [5, 10, 20], "C_s": [0, 50]}, seeds=4, out="s.parquet")``
runs every combination of the grid for every seed and returns one row per run
(a `pyarrow.Table`): the parameters that vary, the run's resonance ratio and
mesh frequency, min/max/rms of K_d, Da, Dv, K_d1 and A_d, and the condition
indicators of the synchronous average of the measured-like housing signal.

- **Seeds.** Seed s sets the parameter ``seed`` (the random tooth errors, when
  ``r > 0``) and the seed of the measured-like signal's noise: one number
  reproduces a row.
- **Where it runs.** A local process pool by default, started with an explicit
  start method ("forkserver" where available, else "spawn": never a fork of a
  process that may hold threads); ``dask="local"`` starts a Dask LocalCluster,
  ``dask="tcp://host:8786"`` uses a running Dask scheduler, and a
  `distributed.Client` is used as it is.  The work is the same function in
  every case, so the table is the same.
- **Resumable.** With `out`, each finished chunk is written at once to
  ``<out>.parts/``; a re-run skips every point already in `out` or in its parts
  and, at the end, merges everything into `out`.  A point is identified by a
  hash of its full parameter set, scenario and signal settings (``point_id``).
- **Progress.** A one-line progress bar on standard error (or a callable
  ``progress(done, total)``).

The table's schema is in docs/diagnostics.md ("Sweep table").
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import multiprocessing as mp
import os
import sys
import time
import uuid
from concurrent.futures import FIRST_COMPLETED, Executor, ProcessPoolExecutor, wait

import numpy as np

from ..diagnostics.indicators import INDICATORS, condition_indicators, run_length
from ..diagnostics.signals import DEFAULT_TONES, Housing, measure
from ..diagnostics.tsa import average
from ..model.modal import modes
from ..model.motor import rated_speed_keeping_slip
from ..model.params import GearboxParams, preset
from ..model.result import SUMMARY_SIGNALS
from ..model.scenarios import SCENARIOS
from ..model.simulate import SimulationError, simulate
from .iso6336 import dynamic_factor, inputs_from_params
from .table import (concat_tables, existing_tables, order_rows, param_type, parts_dir,
                    pyarrow_modules, read_table, remove_parts, write_atomic, write_part)

__all__ = ["sweep", "run_points", "expand", "evaluate", "evaluate_point", "metric_columns", "default_start_method",
           "local_cluster", "LOCAL_CLUSTER_CONFIG",
           "SWEEP_SIGNAL_DEFAULTS", "resonance_points", "fig5_points", "fig5_curves", "resonance_curve",
           "read_table"]

#: Settings of the measured-like signal used for the indicators of a sweep.
#: ``None`` instead of this mapping: indicators of the synchronous average of
#: Da itself (no housing path, no other sources, no noise).
SWEEP_SIGNAL_DEFAULTS = {"snr_db": 20.0, "random_level": 0.2, "tones": "default",
                         "housing": "default", "shaft": "pinion", "revolutions": None}

_STATS = ("min", "max", "rms")
#: Runs one sweep may hold (grid combinations times points times seeds): a million steady
#: runs take days on one machine; more is surely a typing slip (and its list of points alone
#: would fill the memory).
MAX_SWEEP_RUNS = 1_000_000
#: Revolutions summed for the indicators at most (a steady run of 1,000 pinion revolutions
#: of 20 teeth at 128 samples per mesh is 2.6 million samples).
MAX_REVOLUTIONS = 1_000


# ---------------------------------------------------------------------------
# points
# ---------------------------------------------------------------------------

def _base_dict(base):
    if base is None:
        return GearboxParams().to_dict()
    if isinstance(base, str):
        return preset(base).to_dict()
    if isinstance(base, GearboxParams):
        return base.to_dict()
    if isinstance(base, dict):
        return GearboxParams.from_dict(base).to_dict()
    raise ValueError(f"Parameter 'base' must be a preset name, GearboxParams or dict, not "
                     f"{type(base).__name__}.")


def expand(grid=None, points=None, seeds=1, seed0=0):
    """The list of parameter changes of a sweep, in order.

    Parameters
    ----------
    grid : dict, optional
        name -> list of values; every combination is taken (the first name
        varies slowest).
    points : list of dict, optional
        Explicit sets of changes; combined with every grid combination.
    seeds : int
        Monte Carlo draws per combination; draw k sets ``seed = seed0 + k``.
    seed0 : int
        First seed.

    Returns
    -------
    list of dict
        One dict of parameter changes per run, each with ``seed``.
    """
    names = GearboxParams.names()
    grid = dict(grid or {})
    points = [dict(pt) for pt in (points or [{}])]
    for key in list(grid) + [k for pt in points for k in pt]:
        if key not in names:
            GearboxParams(**{key: None})  # raises the unknown-name message
    for key, values in grid.items():
        if isinstance(values, (str, bytes)) or not hasattr(values, "__len__"):
            raise ValueError(f"Grid '{key}' must be a list of values, not {values!r}.")
        if len(values) == 0:
            raise ValueError(f"Grid '{key}' is empty; allowed: at least one value.")
    if isinstance(seeds, bool) or not (isinstance(seeds, (int, np.integer)) and
                                        1 <= seeds <= MAX_SWEEP_RUNS):
        raise ValueError(f"Parameter 'seeds' = {seeds!r}; allowed: an integer from 1 to "
                         f"{MAX_SWEEP_RUNS:,}.")
    if isinstance(seed0, bool) or not (isinstance(seed0, (int, np.integer)) and seed0 >= 0):
        raise ValueError(f"Parameter 'seed0' = {seed0!r}; allowed: an integer >= 0.")
    runs = len(points) * int(seeds)
    for key, values in grid.items():
        runs *= len(values)
    if runs > MAX_SWEEP_RUNS:
        raise ValueError(f"The sweep would hold {runs:,} runs (grid values times points times "
                         f"seeds); allowed: at most {MAX_SWEEP_RUNS:,}.")
    for key, values in grid.items():  # each value in its parameter's range, before any run
        if key != "faults":
            par = GearboxParams.param[key]
            for v in values:
                par._validate(_plain(v))
    has_seed = "seed" in grid or any("seed" in pt for pt in points)
    if has_seed and seeds > 1:
        raise ValueError("Parameter 'seeds' > 1 cannot be combined with 'seed' in the grid or the "
                         "points; allowed: one of the two.")
    keys = list(grid)
    combos = list(itertools.product(*[list(grid[k]) for k in keys])) or [()]
    out = []
    for pt in points:
        for combo in combos:
            change = {**pt, **dict(zip(keys, combo))}
            if has_seed:
                out.append(change)
            else:
                out.extend({**change, "seed": int(seed0 + k)} for k in range(seeds))
    return [{k: _plain(v) for k, v in change.items()} for change in out]


def _plain(v):
    if isinstance(v, np.generic):
        return v.item()
    return v


def _signal_options(signal):
    """The signal settings merged over the defaults, checked before any run."""
    if signal is None:
        return None
    if not isinstance(signal, dict):
        raise ValueError(f"Parameter 'signal' = {signal!r}; allowed: a dict of signal settings "
                         "or None.")
    opts = dict(SWEEP_SIGNAL_DEFAULTS)
    unknown = set(signal) - set(opts)
    if unknown:
        raise ValueError(f"Unknown signal setting {sorted(unknown)[0]!r}; allowed: "
                         f"{', '.join(opts)}.")
    opts.update(signal)
    snr = opts["snr_db"]
    if snr is not None and (isinstance(snr, bool) or not isinstance(snr, (int, float, np.number))
                            or not math.isfinite(snr)):
        raise ValueError(f"Signal setting 'snr_db' = {snr!r}; allowed: a finite number of dB, "
                         "or None for no noise.")
    rl = opts["random_level"]
    if isinstance(rl, bool) or not isinstance(rl, (int, float, np.number)) or not (
            math.isfinite(rl) and rl >= 0):
        raise ValueError(f"Signal setting 'random_level' = {rl!r}; allowed: a finite number >= 0.")
    revs = opts["revolutions"]
    if revs is not None and (isinstance(revs, bool) or not isinstance(revs, (int, np.integer))
                             or not 1 <= revs <= MAX_REVOLUTIONS):
        raise ValueError(f"Signal setting 'revolutions' = {revs!r}; allowed: an integer from 1 "
                         f"to {MAX_REVOLUTIONS}, or None for all recorded.")
    if opts["shaft"] not in ("pinion", "wheel"):
        raise ValueError(f"Signal setting 'shaft' = {opts['shaft']!r}; allowed: pinion, wheel.")
    return opts


def _point_id(values, scenario, options):
    text = json.dumps({"params": values, "scenario": scenario, "options": options},
                      sort_keys=True, default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


# ---------------------------------------------------------------------------
# one run -> one row
# ---------------------------------------------------------------------------

def metric_columns(scenario, indicators=True):
    """Names of the metric columns of a sweep table for `scenario`, in order."""

    cols = ["N", "f_mesh", "f_n", "n_op_rpm", "steps"]
    periods = ["4"] if scenario == "steady" else ["1", "2", "3", "4"]
    for per in periods:
        suffix = "" if scenario == "steady" else f"_p{per}"
        cols += [f"{sig}_{st}{suffix}" for sig in SUMMARY_SIGNALS for st in _STATS]
    if indicators:
        cols += list(INDICATORS)
    return cols


def _indicator_values(result, options, seed):
    r = result if result.meta.get("scenario") == "steady" else result.select(period=4)
    if options is None:
        m = measure(r, housing=None, tones=(), random_level=0.0, snr_db=None, seed=seed)
        shaft, revs = "pinion", None
    else:
        housing = Housing() if options["housing"] == "default" else (
            None if options["housing"] is None else Housing(**options["housing"]))
        tones = DEFAULT_TONES if options["tones"] == "default" else options["tones"]
        m = measure(r, housing=housing, tones=tones, random_level=options["random_level"],
                    snr_db=options["snr_db"], seed=seed)
        shaft, revs = options["shaft"], options["revolutions"]
    a = average(m, shaft, revs)
    return condition_indicators(a.x, a.teeth)


def evaluate(values, scenario="steady", signal=None, indicators=True, max_seconds=60.0):
    """Run one point and return its metrics (a dict over `metric_columns`) and a status.

    Parameters
    ----------
    values : dict
        The full parameter set (``GearboxParams.to_dict()``).
    scenario : {"steady", "full"}
    signal : dict or None
        Settings of the measured-like signal (see `SWEEP_SIGNAL_DEFAULTS`), or
        None for the average of Da itself.
    indicators : bool
        Compute the condition indicators.
    max_seconds : float
        Wall-time limit of the solve. [s]

    Returns
    -------
    metrics : dict
    status : str
        "ok", or "bad input: ...", "solver: ...", "indicators: ..." (metrics NaN
        where missing).
    """
    cols = metric_columns(scenario, indicators)
    row = dict.fromkeys(cols, math.nan)
    try:
        r = simulate(dict(values), scenario, max_seconds=max_seconds)
    except ValueError as exc:
        return row, f"bad input: {exc}"
    except SimulationError as exc:
        return row, f"solver: {exc}"
    meta = r.meta
    row.update(N=meta["N"], f_mesh=meta["f_mesh"], f_n=meta["f_n"], n_op_rpm=meta["n_op_rpm"],
               steps=meta["solver"]["accepted_steps"])
    summary = r.summary()
    for per, stats in summary.items():
        suffix = "" if scenario == "steady" else f"_p{per}"
        for sig in SUMMARY_SIGNALS:
            for st in _STATS:
                v = stats[sig][st]
                key = f"{sig}_{st}{suffix}"
                if key in row:
                    row[key] = math.nan if v is None else float(v)
    status = "ok"
    if indicators:
        try:
            row.update(_indicator_values(r, signal, int(values.get("seed", 0))))
        except ValueError as exc:
            status = f"indicators: {exc}"
    return row, status


def evaluate_point(values, common):
    """`evaluate` with the settings of a sweep in one mapping: the function `sweep` runs.

    `common` holds ``scenario``, ``signal``, ``indicators`` and ``max_seconds``.
    """
    return evaluate(values, common["scenario"], common["signal"], common["indicators"],
                    common["max_seconds"])


def _run_chunk(evaluate_one, chunk, common):
    """Worker entry: ``evaluate_one(values, common)`` for a list of (index, point_id, values).

    Returns a list of row dicts (index, point_id, status, metrics).
    """
    rows = []
    for index, pid, values in chunk:
        metrics, status = evaluate_one(values, common)
        rows.append({"index": index, "point_id": pid, "status": status, "metrics": metrics})
    return rows


def _warm():
    """Worker initializer: import the package and load the compiled kernel once."""
    simulate(settle_mesh=1, show_mesh=1, samples_per_mesh=8)


# ---------------------------------------------------------------------------
# execution
# ---------------------------------------------------------------------------

def default_start_method():
    """"forkserver" where the platform offers it, else "spawn"."""
    return "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"


class _Progress:
    def __init__(self, total, progress, label="sweep"):
        self.total, self.done, self.t0, self.last = total, 0, time.perf_counter(), 0.0
        self.callback = progress if callable(progress) else None
        self.stream = sys.stderr if progress is True else None
        self.label = label
        if self.callback is not None:
            self.callback(0, total)

    def update(self, n):
        self.done += n
        if self.callback is not None:
            self.callback(self.done, self.total)
        now = time.perf_counter()
        if self.stream is not None and (now - self.last > 0.2 or self.done >= self.total):
            self.last = now
            el = now - self.t0
            rate = self.done / el if el > 0 else 0.0
            eta = (self.total - self.done) / rate if rate > 0 else math.inf
            frac = self.done / self.total if self.total else 1.0
            bar = "#" * int(30 * frac) + "." * (30 - int(30 * frac))
            eta_text = f"{eta:5.0f} s" if math.isfinite(eta) else "    ? s"
            self.stream.write(f"\r{self.label} [{bar}] {self.done}/{self.total} "
                              f"{rate:6.1f} runs/s  ETA {eta_text}")
            if self.done >= self.total:
                self.stream.write("\n")
            self.stream.flush()


def _chunks(todo, size, workers=1):
    """Consecutive tasks of at most `size` points; the last ones smaller, so workers end together.

    With two or more workers, tasks keep `size` points while there is plenty of
    work left; once less than two tasks' worth per worker remains, each takes
    half a worker's share of what is left (at least one point), so that no
    worker waits long for another's last task.
    """
    out, i, n = [], 0, len(todo)
    share = 2 * int(workers)
    while i < n:
        k = size if share <= 2 else max(1, min(size, math.ceil((n - i) / share)))
        out.append(todo[i:i + k])
        i += k
    return out


def _run_local(chunks, evaluate_one, common, workers, start_method, executor, on_done):
    if executor is not None:
        futures = {executor.submit(_run_chunk, evaluate_one, c, common) for c in chunks}
        _drain(futures, on_done)
        return
    if workers == 0:
        for c in chunks:
            on_done(_run_chunk(evaluate_one, c, common))
        return
    ctx = mp.get_context(start_method or default_start_method())
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_warm) as ex:
        futures = {ex.submit(_run_chunk, evaluate_one, c, common) for c in chunks}
        try:
            _drain(futures, on_done)
        except BaseException:
            for f in futures:
                f.cancel()
            raise


def _drain(futures, on_done):
    pending = set(futures)
    while pending:
        done, pending = wait(pending, return_when=FIRST_COMPLETED)
        for f in done:
            on_done(f.result())


#: Dask settings of the LocalCluster a sweep starts (see `local_cluster`).
LOCAL_CLUSTER_CONFIG = {
    # glibc keeps freed memory (Dask's default hands back every block above 64 kB)
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
    # no stack sampling of the running task every 10 ms
    "distributed.worker.profile.enabled": False,
    # fewer wake-ups of every event loop: the blocked-loop check and the system monitor
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
}


def local_cluster(workers=1):
    """A Dask LocalCluster set up for sweeps: `workers` processes of one thread each.

    As ``sweep(dask="local")`` starts it, with `LOCAL_CLUSTER_CONFIG`:

    - The worker processes start without Dask's ``MALLOC_TRIM_THRESHOLD_=65536``.
      With it glibc hands every freed block above 64 kB back to the system, and
      a steady run (some 3 MB of arrays) takes about 700 page faults and is
      about a third slower.  A sweep's worker holds a few megabytes at most.  A
      threshold already in this process's environment is kept (an earlier
      default LocalCluster of this process leaves Dask's there).
    - No task profiling, and the event loops' tick and system monitor at 1 s
      and 5 s instead of 20 ms and 0.5 s: an idle two-worker cluster then takes
      about 3 % of a core instead of 12 %, which the workers get back when
      they share the machine with the process that drives the sweep.

    Parameters
    ----------
    workers : int
        Worker processes. [-]

    Returns
    -------
    distributed.LocalCluster
    """
    try:
        import dask.config
        from distributed import LocalCluster
    except ImportError:  # pragma: no cover - depends on the installation
        raise ValueError("Parameter 'dask' needs the 'sweep' extra: pip install 'gearcore-lab[sweep]'.") \
            from None
    with dask.config.set(LOCAL_CLUSTER_CONFIG):
        return LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=True,
                            dashboard_address=":0")


#: How long a sweep waits for a Dask scheduler to answer. [s]
DASK_CONNECT_SECONDS = 10.0


def _run_dask(chunks, evaluate_one, common, dask, workers, on_done):
    try:
        from distributed import Client, as_completed
    except ImportError:  # pragma: no cover - depends on the installation
        raise ValueError("Parameter 'dask' needs the 'sweep' extra: pip install 'gearcore-lab[sweep]'.") \
            from None
    own_cluster = own_client = None
    if isinstance(dask, Client):
        client = dask
    elif dask == "local":
        own_cluster = local_cluster(workers or 1)
        client = own_client = Client(own_cluster)
    elif isinstance(dask, str):
        try:
            client = own_client = Client(dask, timeout=DASK_CONNECT_SECONDS)
        except (OSError, TimeoutError, ValueError) as exc:
            detail = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
            raise ValueError(f"Parameter 'dask' = {dask!r}: no Dask scheduler answered there "
                             f"within {DASK_CONNECT_SECONDS:g} s ({detail}); allowed: 'local' or "
                             "the address of a running scheduler, such as 'tcp://host:8786'.") \
                from None
    else:
        raise ValueError(f"Parameter 'dask' = {dask!r}; allowed: 'local', a scheduler address "
                         "such as 'tcp://host:8786', or a distributed.Client.")
    try:
        futures = [client.submit(_run_chunk, evaluate_one, c, common, pure=False) for c in chunks]
        try:
            # results are gathered in batches as they finish, not one round trip each
            for _, rows in as_completed(futures, with_results=True):
                on_done(rows)
        except BaseException:
            client.cancel(futures)
            raise
    finally:
        if own_client is not None:
            own_client.close()
        if own_cluster is not None:
            own_cluster.close()


def run_points(todo, evaluate_one, common, *, workers=None, dask=None, start_method=None,
               executor=None, chunk_size=None, on_done=None, progress=True, label="sweep"):
    """Evaluate (index, point_id, values) triples on the chosen backend.

    Parameters
    ----------
    todo : list of (int, str, dict)
        The points: index, point id and the values handed to `evaluate_one`.
    evaluate_one : callable
        ``evaluate_one(values, common) -> (metrics dict, status str)``, a module-level
        function (it is sent to the worker processes): `evaluate_point` for a sweep,
        `gearcore.studies.dataset.evaluate_example` for a dataset.
    common : dict
        Settings shared by every point, passed to `evaluate_one` as they are.
    workers, dask, start_method, executor, chunk_size, progress
        As for `sweep`.
    on_done : callable, optional
        ``on_done(rows)`` in this process for each finished chunk (in completion
        order), rows as `_run_chunk` returns them.
    label : str
        The progress bar's name.
    """
    if workers is None:
        workers = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    if not (isinstance(workers, (int, np.integer)) and workers >= 0):
        raise ValueError(f"Parameter 'workers' = {workers!r}; allowed: an integer >= 0 "
                         "(0 runs in this process).")
    if start_method is not None and start_method not in mp.get_all_start_methods():
        raise ValueError(f"Parameter 'start_method' = {start_method!r}; allowed: "
                         f"{', '.join(mp.get_all_start_methods())}.")
    if chunk_size is None:
        chunk_size = max(1, min(32, math.ceil(len(todo) / max(1, 4 * max(workers, 1)))))
    bar = _Progress(len(todo), progress, label)

    def done(rows):
        if on_done is not None:
            on_done(rows)
        bar.update(len(rows))

    chunks = _chunks(todo, int(chunk_size), workers)
    if not chunks:
        return
    if dask is not None:
        _run_dask(chunks, evaluate_one, common, dask, workers, done)
    else:
        _run_local(chunks, evaluate_one, common, workers, start_method, executor, done)


# ---------------------------------------------------------------------------
# tables
# ---------------------------------------------------------------------------

def _param_cell(name, value):
    if name in ("faults", "A"):
        return json.dumps(value)
    return value


def _schema(varied, metrics):
    pa, _ = pyarrow_modules()
    fields = [pa.field("point_id", pa.string()), pa.field("point", pa.int64()),
              pa.field("seed", pa.int64())]
    fields += [pa.field(n, param_type(n)) for n in varied if n != "seed"]
    fields += [pa.field("scenario", pa.string()), pa.field("status", pa.string())]
    fields += [pa.field(c, pa.float64()) for c in metrics]
    fields += [pa.field("params", pa.string())]
    return pa.schema(fields)


def _rows_to_table(rows, meta_by_index, varied, metrics, scenario):
    pa, _ = pyarrow_modules()
    schema = _schema(varied, metrics)
    cols = {f.name: [] for f in schema}
    for row in rows:
        values = meta_by_index[row["index"]]
        cols["point_id"].append(row["point_id"])
        cols["point"].append(row["index"])
        cols["seed"].append(int(values["seed"]))
        for n in varied:
            if n != "seed":
                cols[n].append(_param_cell(n, values[n]))
        cols["scenario"].append(scenario)
        cols["status"].append(row["status"])
        for c in metrics:
            cols[c].append(float(row["metrics"].get(c, math.nan)))
        cols["params"].append(json.dumps(values, sort_keys=True))
    return pa.table(cols, schema=schema)


def sweep(grid=None, *, points=None, base=None, seeds=1, seed0=0, scenario="steady",
          indicators=True, signal=SWEEP_SIGNAL_DEFAULTS, out=None, resume=True, workers=None,
          dask=None, start_method=None, executor=None, chunk_size=None, progress=True,
          max_seconds=60.0):
    """Run a grid of parameter sets (times Monte Carlo seeds) and tabulate the results.

    Parameters
    ----------
    grid : dict, optional
        Parameter name -> list of values; every combination runs.
    points : list of dict, optional
        Explicit parameter changes (combined with every grid combination).
    base : str, GearboxParams or dict, optional
        Parameters the changes apply to: a preset name, parameters, or None
        for the defaults.
    seeds : int
        Monte Carlo draws per combination (seed = seed0, seed0 + 1, ...).
    seed0 : int
        First seed.
    scenario : {"steady", "full"}
        Scenario of every run.  For "full", metrics are per operating period
        and the indicators come from period 4.
    indicators : bool
        Add the condition indicators (see `gearcore.diagnostics.indicators`).
    signal : dict or None
        Settings of the measured-like signal for the indicators, merged over
        `SWEEP_SIGNAL_DEFAULTS` (snr_db, random_level, tones, housing, shaft,
        revolutions); None: indicators of the synchronous average of Da itself.
        ``revolutions`` (default: all complete ones recorded) raises
        ``show_mesh`` to fit unless the sweep sets show_mesh itself.
    out : str or Path, optional
        Parquet file to write; with `resume`, points already there (or in the
        ``.parts`` folder of a run cut short) are not run again.
    resume : bool
        Skip points already done (False: run everything and overwrite).
    workers : int, optional
        Processes (default: the usable cores); 0 runs in this process.  With
        ``dask="local"`` the LocalCluster's workers.
    dask : {"local"} or str or distributed.Client, optional
        Run on Dask: a new LocalCluster, a scheduler address, or a client.
    start_method : {"forkserver", "spawn", ...}, optional
        Start method of the local pool (default `default_start_method`).
    executor : concurrent.futures.Executor, optional
        A pool to reuse instead of starting one (its workers must import gearcore).
    chunk_size : int, optional
        Runs per task at most (default: enough for four tasks per worker, at most
        32); the last tasks are smaller so that the workers finish together.
    progress : bool or callable
        True: a progress bar on stderr; a callable gets (done, total).
    max_seconds : float
        Wall-time limit of each solve. [s]

    Returns
    -------
    pyarrow.Table
        One row per point of this sweep, in sweep order (schema in
        docs/diagnostics.md).
    """
    if scenario not in SCENARIOS:
        raise ValueError(f"Unknown scenario '{scenario}'; allowed: {', '.join(SCENARIOS)}.")
    if executor is not None and not isinstance(executor, Executor):
        raise ValueError("Parameter 'executor' must be a concurrent.futures.Executor.")
    options = _signal_options(signal)
    base_values = _base_dict(base)
    changes = expand(grid, points, seeds, seed0)
    varied = []
    for ch in changes:
        for k in ch:
            if k not in varied:
                varied.append(k)
    if "seed" in varied:
        varied.remove("seed")
    varied.insert(0, "seed")
    revs = None if options is None else options["revolutions"]
    all_values = []
    for ch in changes:
        values = {**base_values, **ch}
        if revs is not None and "show_mesh" not in ch:
            p = GearboxParams.from_dict(values) if _valid(values) else None
            if p is not None:
                values["show_mesh"] = max(values["show_mesh"],
                                          run_length(p, revs, options["shaft"]))
        all_values.append(values)
    metrics = metric_columns(scenario, indicators)
    common = {"scenario": scenario, "signal": options, "indicators": bool(indicators),
              "max_seconds": max_seconds}
    id_options = {"signal": options, "indicators": bool(indicators)}
    ids = [_point_id(v, scenario, id_options) for v in all_values]
    meta_by_index = dict(enumerate(all_values))

    previous = concat_tables(existing_tables(out)) if (out is not None and resume) else None
    done_ids = set() if previous is None else set(previous.column("point_id").to_pylist())
    todo = [(i, pid, all_values[i]) for i, pid in enumerate(ids) if pid not in done_ids]
    new_tables = []
    parts = None
    if out is not None:
        parts = parts_dir(out)
        try:  # writable before any run, not after the last
            parts.mkdir(parents=True, exist_ok=True)
            probe = parts / f".probe-{uuid.uuid4().hex}"
            probe.write_bytes(b"")
            probe.unlink()
        except OSError as exc:
            raise ValueError(f"Parameter 'out' = {str(out)!r} cannot be written: "
                             f"{exc.strerror or exc}.") from None

    def on_done(rows):
        t = _rows_to_table(rows, meta_by_index, varied, metrics, scenario)
        new_tables.append(t)
        if parts is not None:
            write_part(t, out)

    run_points(todo, evaluate_point, common, workers=workers, dask=dask, start_method=start_method,
               executor=executor, chunk_size=chunk_size, on_done=on_done, progress=progress)

    # this sweep's rows: new ones, plus those found done (re-numbered to this sweep's order)
    tables = ([] if previous is None else [previous]) + new_tables
    merged = concat_tables(tables)
    if merged is None:
        merged = _schema(varied, metrics).empty_table()
    merged, n_this = order_rows(merged, ids)
    this = _renumber(merged.slice(0, n_this), ids)
    if out is not None:
        write_atomic(merged if resume else this, out)
        remove_parts(out)
    return this


def _valid(values):
    try:
        GearboxParams.from_dict(values)
        return True
    except ValueError:
        return False


def _renumber(table, ids):
    pa, _ = pyarrow_modules()
    index = {pid: i for i, pid in enumerate(ids)}
    col = pa.array([index[pid] for pid in table.column("point_id").to_pylist()], type=pa.int64())
    return table.set_column(table.schema.get_field_index("point"), "point", col)


# ---------------------------------------------------------------------------
# named curves: the resonance curve and the paper's fig. 5
# ---------------------------------------------------------------------------

#: Changes from the defaults for the resonance curve: a softer mesh (C = 5e8
#: N/m), so that the mesh resonance (f_n about 1.2 kHz) lies inside the motor's
#: speed range (our choice; the default gear reaches N = 1 only at 7000 rpm).
RESONANCE_BASE = {"C": 5.0e8}


def resonance_points(base=None, N=None):
    """Speed changes (n_sync_rpm, n_rated_rpm, slip kept) that put the run at ratios `N`.

    The mesh frequency is proportional to the operating speed, and the
    operating speed to n_sync at a fixed rated slip (docs/model.md 9), so
    n_sync = n_sync0 * N / N0 with N0 the base's resonance ratio.
    """
    values = _base_dict(RESONANCE_BASE if base is None else base)
    p = GearboxParams.from_dict(values)
    N0 = modes(p).N
    N = np.linspace(0.2, 1.6, 29) if N is None else np.asarray(N, dtype=float)
    pts = []
    for n in N:
        s = float(n) / N0
        n_sync = p.n_sync_rpm * s
        pts.append({"n_sync_rpm": round(n_sync, 6),
                    "n_rated_rpm": round(rated_speed_keeping_slip(n_sync, p.n_sync_rpm,
                                                                  p.n_rated_rpm), 6)})
    return values, pts


def resonance_curve(base=None, N=None, **sweep_kwargs):
    """Peak K_d against the resonance ratio over a speed sweep, with ISO 6336-1 K_v.

    Returns the sweep table with the columns ``K_v`` (method B, see
    `gearcore.studies.iso6336`) and ``N_iso`` (ISO's own resonance ratio) added.
    """
    pa, _ = pyarrow_modules()
    values, pts = resonance_points(base, N)
    sweep_kwargs.setdefault("indicators", False)
    table = sweep(points=pts, base=values, **sweep_kwargs)
    inp = inputs_from_params(GearboxParams.from_dict(values))
    kv = dynamic_factor(np.asarray(table.column("n_op_rpm").to_numpy(zero_copy_only=False)), inp)
    table = table.append_column("N_iso", pa.array(np.atleast_1d(kv["N"]), type=pa.float64()))
    return table.append_column("K_v", pa.array(np.atleast_1d(kv["K_v"]), type=pa.float64()))


def fig5_points(e_um=None):
    """Points of the paper's fig. 5: K_d against e for modes (0.1; e; 0), (0.5; e; 0), (0.5; -e; 0)."""
    e_um = np.linspace(0.0, 30.0, 16) if e_um is None else np.asarray(e_um, dtype=float)
    pts = []
    for a_e, sign in ((0.1, 1.0), (0.5, 1.0), (0.5, -1.0)):
        pts += [{"a_e": a_e, "e1_um": float(sign * e), "r": 0.0} for e in e_um]
    return pts


def fig5_curves(base=None, e_um=None):
    """The paper's fig. 5 as a table: a `sweep` of `fig5_points` on `base` (steady runs, in
    this process), each row labelled with its error mode.

    Adds to the sweep's columns ``mode``, the mode as the paper writes it ("(0.1; e; 0)",
    "(0.5; e; 0)", "(0.5; -e; 0)": a_e, the sign of the error, the roughness), and
    ``e_um``, the size of the error |e1_um|. [um]
    """
    pa, _ = pyarrow_modules()
    t = sweep(points=fig5_points(e_um), base=base, workers=0, indicators=False, progress=False)
    e1 = t.column("e1_um").to_pylist()
    # the sign bit, so that the (0.5; -e; 0) mode keeps its label at e = -0.0
    mode = [f"({a:g}; {'-' if math.copysign(1.0, e) < 0 else ''}e; 0)"
            for a, e in zip(t.column("a_e").to_pylist(), e1)]
    return t.append_column("mode", pa.array(mode)).append_column("e_um", pa.array(np.abs(e1)))
