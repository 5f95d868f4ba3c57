"""The result of a simulation: docs/model.md section 11's signals, labelled, plus meta data."""

import copy
import json

import numpy as np

from .params import GearboxParams

__all__ = ["Result", "SIGNALS", "SIGNAL_UNITS", "SUMMARY_SIGNALS", "output_signals", "auto_A"]

#: Output names (docs/model.md 11) in file order.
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


def auto_A(Da4, r1):
    """The constant A of A_d when A = "auto": ``1.05*max(0, -min(Da*r1))`` over period 4 (docs/model.md 11).

    Parameters
    ----------
    Da4 : ndarray
        Circumferential acceleration difference at the samples of period 4. [m/s^2]
    r1 : float
        Pinion base radius. [m]

    Returns
    -------
    A : float
        [N m]; 0 when no sample lies in period 4.
    """
    return 1.05 * max(0.0, float(-np.min(Da4 * r1))) if Da4.size else 0.0


def output_signals(t, period, out, Z, r1, r2, F_nom, M_motor, A, scenario):
    """The signals of docs/model.md 11 from what the kernel gives at the samples.

    Parameters
    ----------
    t : ndarray (n,)
        Sample times. [s]
    period : ndarray (n,)
        Operating period of each sample (1-4). [-]
    out : ndarray (n, 9)
        `gearcore.model.kernel.sample_outputs`: F [N], F_t [N], M1, M_h, M2 [N m], dw2/dt,
        dw3/dt [rad/s^2], tau [-], tooth [-].
    Z : ndarray (n, 8)
        The integrated states in the kernel's layout [phi2, q1, x, q3, w2, s1 = w1 - w2,
        v = r1*w2 - r2*w3, s3 = w3 - w4] (see `gearcore.model.kernel`).
    r1, r2 : float
        Base radii. [m]
    F_nom : float
        Nominal static mesh force M_rN/r2. [N]
    M_motor : float
        The motor's nominal moment M_rN/u [N m]: where |M1 + M_h| is below 1e-6 of it,
        there is no input moment to normalise by, and Kd1 and Ad are NaN.
    A : "auto" or float
        The constant of A_d [N m]; "auto": `auto_A`.
    scenario : {"steady", "full"}
        A steady run's samples are all of period 4.

    Returns
    -------
    signals : dict
        Every name of `SIGNALS` -> ndarray (n,).
    A : float
        The constant of A_d used. [N m]
    """
    F, F_t, M1, M_h, M2, dw2, dw3 = (out[:, k] for k in range(7))
    Da = r2 * dw3 - r1 * dw2
    M_in = M1 + M_h
    # where there is no input moment to divide by (at rest), Kd1 and Ad are NaN
    valid = np.abs(M_in) >= 1e-6 * M_motor
    if A == "auto":
        A = auto_A(Da if scenario == "steady" else Da[period == 4], r1)
    else:
        A = float(A)
    with np.errstate(divide="ignore", invalid="ignore"):
        Kd1 = F * r1 / M_in
        Ad = (A + Da * r1) / M_in
    if not valid.all():
        Kd1[~valid] = np.nan
        Ad[~valid] = np.nan
    # the speeds from the integrated states (as `gearcore.model.simulate.to_public`, column by column);
    # Dv = r2*w3 - r1*w2 is -v itself
    w2 = Z[:, 4].copy()
    w3 = (r1 * Z[:, 4] - Z[:, 6]) / r2
    signals = {
        "t": t, "Kd": F / F_nom, "Da": Da, "Dv": -Z[:, 6],
        "Kd1": Kd1, "Ad": Ad, "F": F, "F_t": F_t, "M1": M1, "M_h": M_h, "M2": M2,
        "w1": Z[:, 4] + Z[:, 5], "w2": w2, "w3": w3, "w4": w3 - Z[:, 7],
        "tau": out[:, 7], "tooth": out[:, 8].astype(np.int16), "period": period,
    }
    return signals, A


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
    """Signals on the sample grid (docs/model.md 11) with `meta` and the `params` that made them.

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
