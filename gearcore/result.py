"""The result of a simulation: MODEL.md section 11's signals, labelled, plus meta data."""

import copy
import json

import numpy as np

from .params import GearboxParams

__all__ = ["Result", "SIGNALS", "SIGNAL_UNITS", "SUMMARY_SIGNALS"]

#: Output names (MODEL.md 11) in file order.
SIGNALS = ("t", "Kd", "Da", "Dv", "Kd1", "Ad", "F", "F_t", "M1", "M_h", "M2",
           "w1", "w2", "w3", "w4", "tau", "tooth", "period")

#: Unit and one-line meaning of each output.
SIGNAL_UNITS = {
    "t": ("s", "time from the start of the run"),
    "Kd": ("-", "dynamic factor F/F_nom"),
    "Da": ("m/s^2", "circumferential acceleration difference r2*dw3/dt - r1*dw2/dt"),
    "Dv": ("m/s", "circumferential velocity difference r2*w3 - r1*w2"),
    "Kd1": ("-", "current dynamic factor F*r1/(M1 + M_h)"),
    "Ad": ("-", "acceleration dynamic coefficient (A + Da*r1)/(M1 + M_h)"),
    "F": ("N", "elastic inter-teeth force"),
    "F_t": ("N", "mesh damping force"),
    "M1": ("N m", "moment of the motor-pinion shaft"),
    "M_h": ("N m", "coupling damping moment"),
    "M2": ("N m", "moment of the wheel-machine shaft"),
    "w1": ("rad/s", "motor speed"),
    "w2": ("rad/s", "pinion speed"),
    "w3": ("rad/s", "wheel speed"),
    "w4": ("rad/s", "driven machine speed"),
    "tau": ("-", "position inside the mesh period"),
    "tooth": ("-", "pinion tooth whose pair is in mesh"),
    "period": ("-", "operating period 1-4"),
}

#: Signals summarised per period by `Result.summary` and ``gearcore simulate --summary``.
SUMMARY_SIGNALS = ("Kd", "Da", "Dv", "Kd1", "Ad")


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [_jsonable(v) for v in obj.tolist()]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


class Result:
    """Signals on the sample grid (MODEL.md 11) with `meta` and the `params` that made them.

    Every name of `SIGNALS` is an attribute holding a numpy array (``r.Kd``,
    ``r["Da"]``).  ``Kd1`` and ``Ad`` are NaN where there is no input moment
    to normalise by (at rest).
    """

    def __init__(self, signals, meta, params):
        self._signals = {k: np.asarray(signals[k]) for k in SIGNALS}
        self.meta = meta
        # the parameters as a dict of values; `params` builds the GearboxParams on first use
        self._params_dict = params if isinstance(params, dict) else params.to_dict()
        self._params = None if isinstance(params, dict) else params

    @property
    def params(self):
        """The `GearboxParams` of this run (a copy: changing it does not change the run)."""
        if self._params is None:
            self._params = GearboxParams.from_dict(self._params_dict)
        return self._params

    def param_value(self, name):
        """The value of parameter `name` in this run (without building `params`)."""
        return self._params_dict[name]

    def params_dict(self):
        """The parameters of this run as a plain dict (a deep copy)."""

        return copy.deepcopy(self._params_dict)

    def __getattr__(self, name):
        signals = self.__dict__.get("_signals")
        if signals is not None and name in signals:
            return signals[name]
        raise AttributeError(name)

    def __getitem__(self, name):
        return self._signals[name]

    def __len__(self):
        return len(self._signals["t"])

    def __repr__(self):
        periods = sorted(set(int(v) for v in np.unique(self.period)))
        return (f"<Result {self.meta.get('scenario')}: {len(self)} samples, periods {periods}, "
                f"T = {self.meta['T'] * 1e3:.4g} ms, N = {self.meta['N']:.3g}>")

    @property
    def signals(self):
        """Name -> array of every output."""
        return dict(self._signals)

    def select(self, period=None, t_min=None, t_max=None):
        """A new Result holding only the samples of one `period` and/or a time window [s]."""
        mask = np.ones(len(self), dtype=bool)
        if period is not None:
            if int(period) not in (1, 2, 3, 4):
                raise ValueError(f"period = {period!r}; allowed: 1, 2, 3 or 4.")
            mask &= self.period == int(period)
        if t_min is not None:
            mask &= self.t >= t_min
        if t_max is not None:
            mask &= self.t <= t_max
        return Result({k: v[mask] for k, v in self._signals.items()}, self.meta, self._params_dict)

    def summary(self):
        """Per period present: min, max and rms of Kd, Da, Dv, Kd1, Ad (NaN skipped)."""
        out = {}
        period = self.period
        periods = sorted(int(v) for v in np.unique(period))
        for per in periods:
            # one period (a steady run): every sample, no mask to apply
            mask = None if len(periods) == 1 else period == per
            stats = {}
            for name in SUMMARY_SIGNALS:
                v = self._signals[name] if mask is None else self._signals[name][mask]
                finite = np.isfinite(v)
                if not finite.all():
                    v = v[finite]
                if v.size:
                    stats[name] = {"min": float(v.min()), "max": float(v.max()),
                                   "rms": float(np.sqrt(np.mean(v * v)))}
                else:
                    stats[name] = {"min": None, "max": None, "rms": None}
            out[str(per)] = stats
        return out

    def meta_json(self):
        """`meta` as JSON text."""
        return json.dumps(_jsonable(self.meta))

    def to_npz(self, path):
        """Write every signal as an array and `meta` (with the parameters) as a JSON string."""
        meta = dict(self.meta)
        meta["params"] = self._params_dict
        np.savez_compressed(path, meta=np.array(json.dumps(_jsonable(meta))), **self._signals)

    def to_csv(self, path):
        """Write one column per signal, a header line of names (units in a comment line)."""
        cols = [self._signals[k] for k in SIGNALS]
        header = ("# " + ", ".join(f"{k} [{SIGNAL_UNITS[k][0]}]" for k in SIGNALS) + "\n"
                  + ",".join(SIGNALS))
        fmt = ["%.17g"] * len(SIGNALS)
        for k in ("tooth", "period"):
            fmt[SIGNALS.index(k)] = "%d"
        np.savetxt(path, np.column_stack(cols), delimiter=",", header=header, comments="",
                   fmt=fmt)

    @classmethod
    def from_npz(cls, path):
        """Read a file written by `to_npz`."""

        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            signals = {k: data[k] for k in SIGNALS}
        params = GearboxParams.from_dict(meta.pop("params"))
        return cls(signals, meta, params.to_dict())
