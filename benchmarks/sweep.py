"""Sweep throughput: steady runs per second on one worker and on two, local pool and Dask.

    python benchmarks/sweep.py [--runs 200] [--repeats 3] [--json]

Four back-ends in one run, each started and warmed once before timing (worker
start-up, imports and loading the compiled kernel are not counted):

- local process pool (forkserver) with 1 and with 2 workers;
- Dask LocalCluster (processes, one thread each, as ``sweep(dask="local")``
  starts it: `gearcore.studies.sweep.local_cluster`) with 1 and with 2 workers.

Each timed sweep runs `--runs` distinct steady points of the default gearbox
(e1_um varied), twice: with the sweep's default metrics and indicators, and
with the summary metrics only (``indicators=False``).  For reference, the
same steady solve is timed in this process without any sweep machinery.
Reported: the median over `--repeats` of runs per second, and the scaling
efficiency rate(2 workers) / (2 * rate(1 worker)).  Targets: >= 100 steady
runs per second per core, >= 80 % efficiency.

The machine may be shared: medians of several repeats, and ratios taken
within this one run.
"""

import argparse
import json
import multiprocessing as mp
import os
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

import gearcore
from gearcore.studies.sweep import _warm, default_start_method, local_cluster, sweep


def _grid(n, offset):
    # distinct points each repeat: nothing is cached anywhere, every run is solved
    return {"e1_um": [round(float(v), 9) for v in np.linspace(1.0, 20.0, n) + offset]}


def _time_sweep(n, repeats, indicators, **backend):
    rates = []
    for k in range(repeats):
        t0 = time.perf_counter()
        table = sweep(_grid(n, 1e-6 * (k + 1) + (0.5e-6 if indicators else 0.0)),
                      indicators=indicators, progress=False, **backend)
        el = time.perf_counter() - t0
        bad = [s for s in table.column("status").to_pylist() if s != "ok"]
        if bad:
            raise RuntimeError(f"benchmark run failed: {bad[0]}")
        rates.append(n / el)
    return statistics.median(rates), rates


def _in_process(n):
    p = gearcore.GearboxParams()
    gearcore.simulate(p)
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        gearcore.simulate(p)
        ts.append(time.perf_counter() - t0)
    return 1.0 / statistics.median(ts)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200, help="steady runs per timed sweep")
    ap.add_argument("--repeats", type=int, default=3, help="timed sweeps per back-end")
    ap.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = ap.parse_args(argv)

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    results = {"cores": cores, "runs": args.runs, "repeats": args.repeats,
               "load_average_at_start": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
               "start_method": default_start_method(),
               "in_process_solves_per_s": _in_process(50)}
    ctx = mp.get_context(default_start_method())
    for workers in (1, 2):
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_warm) as ex:
            sweep(_grid(4 * workers, 0.0), executor=ex, progress=False)  # warm every worker
            for ind in (True, False):
                med, rates = _time_sweep(args.runs, args.repeats, ind, executor=ex,
                                         chunk_size=max(1, args.runs // (8 * workers)))
                results[f"pool_{workers}_{'ind' if ind else 'metrics'}"] = {"median": med, "all": rates}
    try:
        from distributed import Client
    except ImportError:
        print("distributed not installed: pip install 'gearcore[sweep]'", file=sys.stderr)
    else:
        for workers in (1, 2):
            with local_cluster(workers) as cluster, Client(cluster) as client:
                sweep(_grid(4 * workers, 0.0), dask=client, progress=False)
                for ind in (True, False):
                    med, rates = _time_sweep(args.runs, args.repeats, ind, dask=client,
                                             chunk_size=max(1, args.runs // (8 * workers)))
                    results[f"dask_{workers}_{'ind' if ind else 'metrics'}"] = {"median": med,
                                                                                "all": rates}
    # what else ran meanwhile shows in the load average at the end (ours adds up to 2)
    results["load_average_at_end"] = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    for backend in ("pool", "dask"):
        for kind in ("ind", "metrics"):
            one, two = results.get(f"{backend}_1_{kind}"), results.get(f"{backend}_2_{kind}")
            if one and two:
                results[f"{backend}_{kind}_efficiency"] = two["median"] / (2 * one["median"])
    if args.json:
        print(json.dumps(results, indent=2))
        return 0
    print(f"{cores} usable cores, start method {results['start_method']}, {args.runs} steady runs "
          f"per sweep, median of {args.repeats}")
    load = [("?" if v is None else f"{v:.2f}")
            for v in (results["load_average_at_start"], results["load_average_at_end"])]
    print(f"load average at start {load[0]}, at end {load[1]}; in-process solve alone: "
          f"{results['in_process_solves_per_s']:.1f} runs/s")
    print(f"{'back-end':<22}{'what':<22}{'1 worker':>12}{'2 workers':>12}{'efficiency':>12}")
    for backend, label in (("pool", "local pool"), ("dask", "Dask LocalCluster")):
        for kind, what in (("ind", "metrics + indicators"), ("metrics", "metrics only")):
            one, two = results.get(f"{backend}_1_{kind}"), results.get(f"{backend}_2_{kind}")
            if not one:
                continue
            eff = results.get(f"{backend}_{kind}_efficiency", float("nan"))
            print(f"{label:<22}{what:<22}{one['median']:>9.1f} /s{two['median']:>9.1f} /s"
                  f"{100 * eff:>11.0f}%")
    return 0


if __name__ == "__main__":
    sys.exit(main())
