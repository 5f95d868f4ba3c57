"""The cost of a run, estimated in the server before it starts: refused above its budget.

Cheap (a 4x4 eigenproblem): the runner asks before every solve and job, so a
request that would hold a worker for minutes is refused at once, with the
estimate and what to change.
"""

from __future__ import annotations

from types import SimpleNamespace

from gearcore import GearboxParams
from gearcore.model.scenarios import sample_times
from gearcore.model.simulate import derived, max_step

__all__ = ["STEP_BUDGET", "JOB_STEP_BUDGET", "HEAVY_STEPS", "F_ACCURACY_HZ", "estimate_steps",
           "cost_message"]

#: Solver steps a dashboard run may need at most, per scenario (about 400 times the
#: default gearbox's: 8,200 steady and 72,000 full steps).  Beyond it the run is
#: refused before it starts, with the estimate and what to change.
STEP_BUDGET = {"steady": 5_000_000, "full": 20_000_000}
#: A tab's job (dozens of steady runs, or one long one) may start only if one steady run of
#: its parameters needs at most this many steps.
JOB_STEP_BUDGET = 500_000
#: A solve estimated above this many steps is "heavy" (seconds of a worker's time; the
#: defaults need 6,800 steady and 71,000 full steps, every preset under 160,000): heavy
#: solves of all pages together take at most all workers but one, so the other pages'
#: solves always find a worker (`SolverPool.heavy_full`).
HEAVY_STEPS = 3_000_000
#: Above this fastest natural frequency the integrator's step is set by accuracy on the
#: fast mode rather than by the step limit, and the steps grow with its square
#: (measured: 2.0x, 3.7x, 6.3x the step-limit count at 173, 315 and 546 kHz). [Hz]
F_ACCURACY_HZ = 86_000.0


def estimate_steps(values, scenario):
    """Solver steps a run of `values` (a parameter dict) and `scenario` needs, about.

    From what fixes the step of the explicit integrator: at most an eighth of the
    shorter of the mesh period and the fastest natural period (`simulate.max_step`),
    over the simulated time; above `F_ACCURACY_HZ` the fast mode's accuracy makes
    it smaller still, in proportion.

    Returns (steps, details) with details the fastest natural frequency ``f_max_hz``,
    the step ``h`` [s] and the simulated time ``duration`` [s]; raises ValueError for
    parameters that do not validate.
    """
    p = SimpleNamespace(**GearboxParams.validated(dict(values)))
    d = derived(p)
    h = max_step(d)
    t = sample_times(scenario, d["T"], p)
    duration = float(t[-1]) if t.size else 0.0
    f_max = d["f_max_hz"]
    steps = duration / h * max(1.0, f_max / F_ACCURACY_HZ)
    return steps, {"f_max_hz": f_max, "f_n": d["f_n"], "h": h, "duration": duration}


def cost_message(values, scenario, budget=None, what=None):
    """'' if a run is within its step budget, else the message that refuses it."""
    budget = STEP_BUDGET.get(scenario, STEP_BUDGET["full"]) if budget is None else budget
    try:
        steps, d = estimate_steps(values, scenario)
    except (ValueError, TypeError, KeyError):
        return ""  # the solve itself gives the parameter's message
    if steps <= budget:
        return ""
    what = what or f"This {scenario} run"
    return (f"{what} would need about {steps:.2g} solver steps (allowed: at most {budget:,}): "
            f"the fastest natural frequency is {d['f_max_hz']:.3g} Hz (mesh mode f_n = "
            f"{d['f_n']:.3g} Hz), so each step is at most {d['h']:.2g} s over {d['duration']:.3g} s "
            "simulated. Raise the inertias (I_s, I_1p, I_2p, I_m) or lower the stiffnesses "
            "(C, k1, k2); your settings are kept.")
