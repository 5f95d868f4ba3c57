"""The run as it travels from the session's runner to the plots and the files.

A `Run` is the `gearcore.Result` a worker made, with the number (`generation`) and
the scenario of the request it answers.  It is not copied on the way: the plots, the
readouts and the downloads read the same arrays.
"""

from __future__ import annotations

import numpy as np

import gearcore
from gearcore import GearboxParams

__all__ = ["Run", "as_run", "regime", "RESONANCE_BAND"]

#: Resonance ratio N = f_mesh/f_n counted as "at resonance" (inclusive).
RESONANCE_BAND = (0.8, 1.2)


def regime(N):
    """"under", "at" or "over" resonance for the resonance ratio N (see RESONANCE_BAND)."""
    lo, hi = RESONANCE_BAND
    if N < lo:
        return "under"
    if N <= hi:
        return "at"
    return "over"


class Run(gearcore.Result):
    """A finished run as the plots, the readouts and the files take it: the
    `gearcore.Result` of one request, with the request's `generation` and `scenario`.

    `params` is the run's parameters as plain values (a dict, as the address and the
    controls hold them); `gearcore_params()` gives them as `GearboxParams`.  `of`
    wraps a worker's Result without copying its arrays.
    """

    def __init__(self, generation, scenario, signals, meta, params=None):
        self._signals = {k: np.asarray(v) for k, v in signals.items()}
        self.meta = meta
        self._params_dict = dict(params or {})
        self._params = None
        self.generation, self.scenario = generation, scenario

    @classmethod
    def of(cls, generation, scenario, result):
        """The Run of request `generation` from a worker's `gearcore.Result`."""
        run = cls.__new__(cls)
        run.__dict__.update(result.__dict__)
        run.generation, run.scenario = generation, scenario
        return run

    @property
    def params(self):
        """The run's parameters as plain values (name -> value)."""
        return self._params_dict

    def gearcore_params(self):
        """The run's parameters as `GearboxParams`."""
        return GearboxParams.from_dict(self._params_dict)

    def as_result(self):
        """The same run as a plain `gearcore.Result` (its `params` a `GearboxParams`;
        the same arrays, not a copy)."""
        result = gearcore.Result.__new__(gearcore.Result)
        result.__dict__.update(self.__dict__)
        del result.__dict__["generation"], result.__dict__["scenario"]
        result._params = None
        return result

    def status(self):
        """The status line of the run: the mesh and natural frequencies, the regime, the
        solve's wall time."""
        m = self.meta
        N = m["N"]
        wall = m.get("solver", {}).get("wall_time_s", float("nan"))
        return (f"mesh frequency f_mesh = {m['f_mesh']:.4g} Hz at {m['n_op_rpm']:.5g} rpm · "
                f"mesh-mode natural frequency f_n = {m['f_n']:.4g} Hz (T_n = {m['T_n'] * 1e3:.4g} ms) · "
                f"N = f_mesh/f_n = {N:.3g}: {regime(N)} resonance · "
                f"solved in {wall * 1e3:.0f} ms ({self.scenario}, {len(self._signals['t']):,} samples)")

    def as_mapping(self):
        """The view `gearcore.plotting.frames.frame` reads (the same arrays, not a copy)."""
        return {"signals": self._signals, "meta": self.meta, "params": self._params_dict}


def as_run(generation, scenario, answer):
    """The Run of a runner's answer: a `gearcore.Result`, or the worker's dict of one."""
    if isinstance(answer, gearcore.Result):
        return Run.of(generation, scenario, answer)
    return Run(generation, scenario, answer["signals"], answer["meta"], answer["params"])
