"""Solver speed: gearcore's compiled kernel against scipy on a plain-Python right-hand side.

    python -m benchmarks.solver [--repeat N] [--against DIR]

Prints, in one run on this machine:
- the median wall time after warm-up of `simulate()` for the `steady` and `full`
  scenarios with the default parameters, and their RHS evaluations;
- the same steady case solved by `scipy.integrate.solve_ivp` (RK45, the same
  Dormand-Prince 5(4) pair) on the plain-Python right-hand side of
  tests/oracle/model.py, at the loosest tolerance of a ladder whose error against a
  tight reference is no larger than gearcore's, and the ratio of the two times;
- the wall time of a fresh process's first `simulate()` with the numba cache present
  (import of gearcore and the call separately);
- with ``--against DIR`` (a source tree of another version, e.g. made by
  ``git archive REV | tar -x -C DIR``): both versions' steady and full runs timed in
  turn, round after round, each in a process of its own, and the ratio of the medians:
  on a shared machine the load falls on both alike.  Wall time and the calling
  thread's CPU time (which leaves out waits for a core) are both given.

Targets (2-core machine): steady <= 10 ms, full <= 130 ms, ratio >= 250x, fresh
process first simulate <= 1 s.
"""

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

import gearcore
from gearcore.model.simulate import derived
from tests.oracle import model as plain

ROOT = Path(__file__).resolve().parents[1]


def median_time(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times


def errors(Kd, Da, ref):
    return (float(np.max(np.abs(Kd - ref.Kd))),
            float(np.max(np.abs(Da - ref.Da)) / (ref.Da.max() - ref.Da.min())))


def scipy_steady(p, rtol):
    """Steady scenario by solve_ivp(RK45) on the plain-Python RHS; returns (Kd, Da, nfev)."""
    m = plain.model_constants(p.to_dict(), "steady")
    y0 = plain.initial_state(m)
    t_eval = plain.sample_times(m)
    # absolute tolerances on the same scales gearcore uses: angles to a fraction of
    # the static mesh deflection over the radius, speeds relative to w_op
    d = derived(p)
    atol = np.array([rtol * d["F_nom"] / d["C_m"] / d["r2"]] * 4 + [rtol * d["w_op"]] * 4)
    sol = solve_ivp(plain.rhs, (0.0, t_eval[-1]), y0, method="RK45", rtol=rtol, atol=atol,
                    t_eval=t_eval, args=(m,))
    if not sol.success:
        raise RuntimeError(sol.message)
    out = plain.outputs(t_eval, sol.y.T, m)
    return out["Kd"], out["Da"], sol.nfev


def fresh_process(repeat):
    code = ("import time; t0 = time.perf_counter(); import gearcore; t1 = time.perf_counter(); "
            "gearcore.simulate(); t2 = time.perf_counter(); print(t1 - t0, t2 - t1)")
    imports, calls = [], []
    for _ in range(repeat):
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True, cwd=ROOT).stdout.split()
        imports.append(float(out[0]))
        calls.append(float(out[1]))
    return statistics.median(imports), statistics.median(calls)


# wall time and the thread's CPU time of each call (the CPU time leaves out the time the
# process waited for a core, so on a busy machine it is the steadier of the two)
_TIMER = ("import sys, time, statistics; import gearcore; "
          "p = gearcore.GearboxParams(); gearcore.simulate(p); gearcore.simulate(p, 'full'); "
          "ts = []; tf = []; cs = []; cf = []\n"
          "for _ in range({n}):\n"
          "    t0 = time.perf_counter(); c0 = time.thread_time(); gearcore.simulate(p)\n"
          "    ts.append(time.perf_counter() - t0); cs.append(time.thread_time() - c0)\n"
          "for _ in range(max(1, {n} // 4)):\n"
          "    t0 = time.perf_counter(); c0 = time.thread_time(); gearcore.simulate(p, 'full')\n"
          "    tf.append(time.perf_counter() - t0); cf.append(time.thread_time() - c0)\n"
          "print(gearcore.__file__, statistics.median(ts), statistics.median(tf), "
          "statistics.median(cs), statistics.median(cf))")


def interleaved(other, rounds=5, n=12):
    """Median steady and full times of this tree and of `other`, timed in turn.

    Returns, per tree: (steady wall, full wall, steady CPU, full CPU) [s], each the
    median of the rounds' medians.
    """
    times = {str(ROOT): ([], [], [], []), str(other): ([], [], [], [])}
    for _ in range(rounds):
        for root in times:
            out = subprocess.run([sys.executable, "-c", _TIMER.format(root=root, n=n)],
                                 capture_output=True, text=True, check=True, cwd=root).stdout.split()
            if not out[0].startswith(root):
                raise RuntimeError(f"imported {out[0]}, not the tree {root}")
            for k in range(4):
                times[root][k].append(float(out[1 + k]))
    return {root: tuple(statistics.median(v) for v in lists) for root, lists in times.items()}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=21, help="timed runs of steady (full: a third)")
    ap.add_argument("--against", default=None, help="source tree of another version to time in turn")
    args = ap.parse_args()
    p = gearcore.GearboxParams()

    gearcore.simulate(p)  # warm-up: loads (or compiles) the numba cache
    gearcore.simulate(p, "full")
    t_steady, _ = median_time(lambda: gearcore.simulate(p), args.repeat)
    t_full, _ = median_time(lambda: gearcore.simulate(p, "full"), max(3, args.repeat // 3))
    r = gearcore.simulate(p)
    rf = gearcore.simulate(p, "full")
    ref = gearcore.simulate(p, rtol=1e-11)
    ours = errors(r.Kd, r.Da, ref)
    print(f"gearcore steady: median {t_steady * 1e3:.2f} ms, {r.meta['solver']['rhs_evaluations']} RHS "
          f"evaluations, error vs rtol=1e-11: max|dKd| = {ours[0]:.2e}, max|dDa|/range = {ours[1]:.2e}")
    print(f"gearcore full:   median {t_full * 1e3:.1f} ms, {rf.meta['solver']['rhs_evaluations']} RHS "
          f"evaluations, {len(rf)} samples")

    chosen = None
    for rtol in (1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11):
        t0 = time.perf_counter()
        Kd, Da, nfev = scipy_steady(p, rtol)
        elapsed = time.perf_counter() - t0
        err = errors(Kd, Da, ref)
        print(f"  scipy RK45 rtol={rtol:.0e}: {elapsed:.2f} s, {nfev} RHS evaluations, "
              f"max|dKd| = {err[0]:.2e}, max|dDa|/range = {err[1]:.2e}")
        if err[0] <= ours[0] and err[1] <= ours[1]:
            chosen = (rtol, elapsed)
            break
    if chosen is None:
        chosen = (rtol, elapsed)
        print("  (no rung of the ladder matched gearcore's accuracy; the last is used)")
    print(f"scipy steady at matching accuracy (rtol={chosen[0]:.0e}): {chosen[1]:.2f} s; "
          f"ratio {chosen[1] / t_steady:.0f}x")

    if args.against:
        got = interleaved(Path(args.against).resolve())
        us, them = got[str(ROOT)], got[str(Path(args.against).resolve())]
        for what, k in (("wall time", 0), ("CPU time", 2)):
            print(f"in turn with {args.against} (5 rounds, medians of the rounds' medians), "
                  f"{what}: steady {us[k] * 1e3:.2f} ms against {them[k] * 1e3:.2f} ms (ratio "
                  f"{us[k] / them[k]:.3f}), full {us[k + 1] * 1e3:.1f} ms against "
                  f"{them[k + 1] * 1e3:.1f} ms (ratio {us[k + 1] / them[k + 1]:.3f})")

    imp, call = fresh_process(5)
    print(f"fresh process, numba cache present: import gearcore {imp * 1e3:.0f} ms, first simulate() "
          f"{call * 1e3:.0f} ms, together {(imp + call) * 1e3:.0f} ms (medians of 5)")


if __name__ == "__main__":
    main()
