"""Solver accuracy against the independent oracle, and time, for a ladder of tolerances.

    python -m benchmarks.accuracy [--cases N] [--workers W] [--oracle-cache DIR]

For the randomised parameter sets of tests/test_oracle.py (tests/oracle/random_cases.py,
the same seed) the oracle (tests/oracle, plain Python, DOP853 at rtol 1e-10) is solved
once per case; gearcore then runs every case at each tolerance of the ladder.  Printed
per tolerance:

- the median wall time and RHS evaluations of the default steady and full runs;
- over the well-conditioned random cases (the oracle at rtol 1e-8 and 1e-10 within 1e-4
  of every output's range), the worst error of each of the five outputs as a share of its
  range (tests/oracle/compare.py), and how many cases have all five within 1e-3.
"""

import argparse
import multiprocessing
import pickle
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

import gearcore
from tests.oracle import oracle_solve
from tests.oracle.compare import OUTPUTS, output_errors
from tests.oracle.random_cases import draw_cases


SEED = 20261216
ATOL = np.array([1e-15] * 4 + [1e-12] * 4)
LADDER = (1e-5, 3e-6, 2e-6, 1e-6, 3e-7, 1e-7, 1e-8)


class _Sol:
    def __init__(self, o):
        self.__dict__.update(o)


def _oracle_pair(v, cache=None):
    """The oracle at rtol 1e-10 and its conditioning (against rtol 1e-8).  With `cache` (a
    file path), the two solves are read from it if present, else written to it."""
    full = gearcore.GearboxParams(**v).to_dict()
    if cache is not None and Path(cache).exists():
        with open(cache, "rb") as fh:
            o, probe = pickle.load(fh)
    else:
        o = oracle_solve(full, "steady", 1e-10, ATOL)
        probe = oracle_solve(full, "steady", 1e-8, ATOL)
        if cache is not None:
            with open(cache, "wb") as fh:
                pickle.dump((o, probe), fh)
    return o, max(output_errors(_Sol(probe), o, full).values())


def median_time(fn, repeat):
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), r


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=26)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--oracle-cache", default=None,
                    help="folder for the oracle's solves (oracle_<k>.pkl; the oracle does not "
                         "change with gearcore, so a second run can reuse them)")
    args = ap.parse_args()
    cases = draw_cases(args.cases, SEED)
    caches = [None if args.oracle_cache is None else str(Path(args.oracle_cache) / f"oracle_{k}.pkl")
              for k in range(len(cases))]
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(args.workers, mp_context=ctx) as pool:
        solved = list(pool.map(_oracle_pair, cases, caches))
    good = [k for k, (_, cond) in enumerate(solved) if cond <= 1e-4]
    print(f"{len(good)} of {len(cases)} random cases well-conditioned")
    p = gearcore.GearboxParams()
    print("| rtol | steady [ms] | full [ms] | RHS evals steady / full | worst error / range: "
          + " ".join(OUTPUTS) + " | cases within 1e-3 |")
    for rtol in LADDER:
        gearcore.simulate(p, rtol=rtol)
        ts, rs = median_time(lambda: gearcore.simulate(p, rtol=rtol), 11)
        tf, rf = median_time(lambda: gearcore.simulate(p, "full", rtol=rtol), 3)
        worst = dict.fromkeys(OUTPUTS, 0.0)
        within = 0
        for k in good:
            v = cases[k]
            e = output_errors(gearcore.simulate(v, rtol=rtol), solved[k][0],
                              gearcore.GearboxParams(**v).to_dict())
            for name in OUTPUTS:
                worst[name] = max(worst[name], e.get(name, 0.0), e.get(name + "_nan", 0.0))
            within += max(e.values()) <= 1e-3
        print(f"| {rtol:.0e} | {ts * 1e3:.1f} | {tf * 1e3:.0f} | "
              f"{rs.meta['solver']['rhs_evaluations']} / {rf.meta['solver']['rhs_evaluations']} | "
              + " ".join(f"{worst[n]:.1e}" for n in OUTPUTS) + f" | {within} of {len(good)} |",
              flush=True)


if __name__ == "__main__":
    main()
