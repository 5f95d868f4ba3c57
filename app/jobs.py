"""What the solver's worker processes run: no panel, no Bokeh.

A spawned worker unpickles each job by its module's name, so everything here
imports only gearcore, numpy and (for the sweep tables) pyarrow: a worker that
ran every kind of job has not imported panel or bokeh
(tests/test_jobs.py checks its ``sys.modules``).

- `solve`: one run of the dashboard; returns the `gearcore.Result` itself (a
  Result pickles as it is), or a `Failure`.
- `run_job`: any other function (a tab's diagnosis or sweep) under a time limit
  and a cancellation mark; returns its value, or a `Failure`.
- `resonance_job`, `fig5_job`, `likeness_job`: the Sweep tab's named sweeps.

The pool shares arrays with the workers, one slot per session (see `app.pool`):
``cancel[slot] = g`` asks the worker to stop every solve of that session numbered
g or lower (`solve`'s progress callback checks it between chunks of the
integration), ``progress[slot]`` is the fraction done, ``worker_pid[slot]`` the
pid of the worker that took the slot's solve (0 while it waits in the queue) and
``started[slot]`` the wall time it did (the time limit counts from there); the
same marks, numbered apart, for the session's tab jobs.
"""

from __future__ import annotations

import os
import signal
import time
from dataclasses import dataclass

import numpy as np

import gearcore
from gearcore.studies.paper import coupling_damping_likeness
from gearcore.studies.sweep import RESONANCE_BASE, fig5_curves, resonance_curve

__all__ = ["Failure", "solve", "run_job", "resonance_job", "fig5_job", "likeness_job",
           "JOB_CHECK_SECONDS"]

#: Interval of the alarm that checks a job's cancellation mark and time limit. [s]
JOB_CHECK_SECONDS = 0.1

_CANCEL = None
_PROGRESS = None
_STARTED = None
_WORKER_PID = None
_JOB_CANCEL = None
_JOB_STARTED = None
_JOB_PID = None


@dataclass(frozen=True)
class Failure:
    """A solve or job that gave no answer: cancelled, or an error the user is told about.

    Attributes
    ----------
    status : {"cancelled", "error"}
    kind : {"input", "solver", "time", "internal", ""}
        What failed: the parameters, the solver (`reason` and the time `t` [s] where it
        stopped), the job's time limit, or anything else.
    message : str
    """

    status: str
    kind: str = ""
    message: str = ""
    reason: str = ""
    t: float = 0.0


CANCELLED = Failure("cancelled")


def init_worker(cancel, progress, started, worker_pid, barrier, jobs=None):
    """Worker initializer: keep the shared arrays, load the compiled kernel, wait for the others.

    The barrier holds every worker until all have loaded the kernel, so the
    warm-up tasks land one per worker and `SolverPool.wait_ready` means ready.
    """
    global _CANCEL, _PROGRESS, _STARTED, _WORKER_PID, _JOB_CANCEL, _JOB_STARTED, _JOB_PID
    _CANCEL, _PROGRESS, _STARTED, _WORKER_PID = cancel, progress, started, worker_pid
    if jobs is not None:
        _JOB_CANCEL, _JOB_STARTED, _JOB_PID = jobs
    gearcore.simulate(scenario="steady", settle_mesh=0, show_mesh=2)
    try:
        barrier.wait(timeout=120)
    except Exception:  # noqa: BLE001 - a worker that never came: go on without it
        pass


def warm():
    """A no-op task; submitting one per worker starts them all at once."""
    return os.getpid()


def _error(exc, what):
    """The `Failure` of an exception raised by a solve or a job (`what`: "run" or "job")."""
    if isinstance(exc, gearcore.SimulationError):
        return Failure("error", "solver", str(exc), exc.reason, exc.t)
    if isinstance(exc, ValueError):
        return Failure("error", "input", str(exc))
    if isinstance(exc, MemoryError):
        return Failure("error", "internal", f"the {what} needs more memory than the server has")
    return Failure("error", "internal", f"{type(exc).__name__}: {exc}")


def solve(slot, generation, params, scenario, max_seconds):
    """Run one simulation in a worker: the `gearcore.Result`, or a `Failure`."""
    if slot >= 0 and _STARTED is not None:
        _WORKER_PID[slot] = os.getpid()  # who runs it, should the pool break meanwhile
        _STARTED[slot] = time.time()  # the time limit counts from here, not from submission

    def progress(fraction):
        if slot < 0 or _CANCEL is None:
            return True
        _PROGRESS[slot] = fraction
        return _CANCEL[slot] < generation

    try:
        return gearcore.simulate(params, scenario, max_seconds=max_seconds, progress=progress)
    except gearcore.SimulationCancelled:
        return CANCELLED
    except Exception as exc:  # noqa: BLE001 - reported to the user, the worker stays up
        return _error(exc, "run")


class _JobStop(BaseException):
    """Raised in a worker's job by its alarm: cancelled or past its time limit.

    A BaseException, so that code catching Exception (a sweep records a failed
    point and goes on) lets it through.
    """


def run_job(slot, generation, fn, args, max_seconds):
    """Run ``fn(*args)`` (a tab's job: a diagnosis, a sweep) in a worker: its value, or a `Failure`.

    Every `JOB_CHECK_SECONDS` an alarm (SIGALRM, in the worker's main thread,
    which runs the job) looks at the session's job mark (``job_cancel[slot] >=
    generation``: a newer job of the same tab, or the page closed) and at the
    time limit, and stops the job.  The compiled kernel returns to Python every
    few milliseconds, so the alarm is served within about that.
    """
    if slot >= 0 and _JOB_STARTED is not None:
        _JOB_PID[slot] = os.getpid()
        _JOB_STARTED[slot] = time.time()
    deadline = time.monotonic() + max_seconds
    why = []

    def stopped():
        if slot >= 0 and _JOB_CANCEL is not None and _JOB_CANCEL[slot] >= generation:
            return "cancelled"
        if time.monotonic() > deadline:
            return "time"
        return None

    def alarm(signum, frame):
        reason = stopped()
        if reason is not None and not why:
            why.append(reason)
            raise _JobStop(reason)

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, JOB_CHECK_SECONDS, JOB_CHECK_SECONDS)
    try:
        value = fn(*args)
        reason = stopped()
        if reason is not None:  # stopped, but the job caught it as one failed point
            why.append(reason)
            raise _JobStop(reason)
    except _JobStop:
        value = None
    except Exception as exc:  # noqa: BLE001 - reported to the user, the worker stays up
        return _error(exc, "job")
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)
    if why:
        if why[0] == "time":
            return Failure("error", "time", f"it ran past its limit of {max_seconds:g} s and was stopped")
        return CANCELLED
    return value


# --------------------------------------------------------------------------
# The Sweep tab's named sweeps (app.sweep_view draws them)
# --------------------------------------------------------------------------
def resonance_job(params):
    """Peak K_d and ISO K_v against N for `params` (a dict) with a softer mesh."""
    base = {**params, **RESONANCE_BASE, "faults": params.get("faults", [])}
    return resonance_curve(base=base, workers=0, progress=False)


def fig5_job(params):
    """Peak K_d against e for the three error modes of the paper's fig. 5 (a table)."""
    return fig5_curves(gearcore.GearboxParams.from_dict(params), np.linspace(0.0, 30.0, 11))


def likeness_job(params):
    """r(K_d, Δa) and r(K_d, Δv) against C_s for `params` (a table; gearcore.studies.paper)."""
    import pyarrow as pa  # optional (the sweep extra), as in gearcore.studies.sweep

    c = coupling_damping_likeness(gearcore.GearboxParams.from_dict(params))
    n = len(c["C_s"])
    return pa.table({"point": list(range(n)), "C_s": c["C_s"], "r_Kd_Da": c["r_Kd_Da"],
                     "r_Kd_Dv": c["r_Kd_Dv"], "least_C_s": [c["least"]] * n,
                     "estimate_C_s": [c["estimate"]] * n, "status": ["ok"] * n})
