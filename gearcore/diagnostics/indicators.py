"""Condition indicators of a synchronous average, after Lebold et al. (2000).

Every indicator is a plain function of arrays (one revolution of an average,
or a derived signal of it, see `gearcore.diagnostics.tsa`).  ``x`` is the average, ``d``
its difference signal, ``r`` its residual signal, N the samples per
revolution, bars are means, ``A(k)`` the amplitude of shaft order k in the
order spectrum and z the teeth on the averaged shaft.

======================  =======================================================  ==========
indicator               definition                                               source
======================  =======================================================  ==========
``rms``                 sqrt(mean(x^2))                                          [1]
``crest_factor``        max|x| / rms(x)                                          [1]
``kurtosis``            N sum (x - xbar)^4 / [sum (x - xbar)^2]^2                [1]
``fm0``                 (max x - min x) / sum_k A(k z),  all mesh harmonics      [2]
``fm4``                 N sum (d - dbar)^4 / [sum (d - dbar)^2]^2                [2]
``m6a``                 N^2 sum (d - dbar)^6 / [sum (d - dbar)^2]^3              [3]
``m8a``                 N^3 sum (d - dbar)^8 / [sum (d - dbar)^2]^4              [3]
``na4``                 m4(r) / [ (1/M) sum_j var(r_j) ]^2                       [4]
``nb4``                 m4(E) / [ (1/M) sum_j var(E_j) ]^2                       [5]
``energy_ratio``        rms(d) / rms(x - xbar - d)                               [6]
``sideband_level``      [A(z - 1) + A(z + 1)] / std(x)                           [1]
======================  =======================================================  ==========

m4 is the fourth central moment (1/N) sum (v - vbar)^4 and var the variance
(1/N) sum (v - vbar)^2.  NA4 and NB4 normalise by the variance averaged over
the run ensemble j = 1..M, the records taken so far (pass the earlier ones as
`history`); for one record alone they are the kurtosis of r and of E.  E is
the envelope (modulus of the analytic signal) of x band-passed to orders
z - B .. z + B, B = (z - 1)//2: the mesh fundamental and every sideband nearer
to it than to order 0 or to the second harmonic.  x - xbar - d is the regular
meshing part: shaft orders, mesh harmonics and their first-order sidebands.

For Gaussian white noise FM4, NA4 and the kurtosis tend to 3, M6A to 15 and
M8A to 105 (the 4th, 6th and 8th standardised moments of a normal law).

References
----------
.. [1] M. Lebold, K. McClintic, R. Campbell, C. Byington and K. Maynard,
   "Review of vibration analysis methods for gearbox diagnostics and
   prognostics", Proc. 54th Meeting of the Society for Machinery Failure
   Prevention Technology, Virginia Beach, VA, 2000, 623-634.
.. [2] R. M. Stewart, "Some useful data analysis techniques for gearbox
   diagnostics", Report MHM/R/10/77, Machine Health Monitoring Group,
   Institute of Sound and Vibration Research, University of Southampton, 1977.
.. [3] H. R. Martin, "Statistical moment analysis as a means of surface damage
   detection", Proc. 7th International Modal Analysis Conference, Las Vegas,
   1989, 1016-1021.
.. [4] J. J. Zakrajsek, D. P. Townsend and H. J. Decker, "An analysis of gear
   fault detection methods as applied to pitting fatigue failure data",
   NASA TM-105950, 1993.
.. [5] J. J. Zakrajsek, R. F. Handschuh and H. J. Decker, "Application of fault
   detection techniques to spiral bevel gear fatigue data", NASA TM-106467,
   1994.
.. [6] N. S. Swansson, "Application of vibration signal analysis techniques to
   signal monitoring", Conference on Friction and Wear in Engineering,
   Institution of Engineers, Australia, Barton, 1980, 262-267.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..model.params import GearboxParams
from ..model.simulate import simulate
from .envelope import band_analytic
from .signals import DEFAULT_TONES, Housing, measure, shaft_teeth
from .spectra import order_amplitudes, order_spectrum
from .tsa import (DEFAULT_SHAFT_HARMONICS, _keep, average, difference_mask, mesh_harmonics,
                  regular_mask, residual_signal)

__all__ = [
    "INDICATORS", "rms", "crest_factor", "kurtosis", "fm0", "fm4", "m6a", "m8a", "na4", "nb4",
    "energy_ratio", "sideband_level", "envelope", "condition_indicators", "Diagnosis",
    "diagnose", "run_length", "LIMITS", "indicator_limits", "limit_status",
]

#: Names of the indicators, in table order, with a one-line meaning.
INDICATORS = {
    "rms": "root mean square of the average",
    "crest_factor": "peak over rms of the average",
    "kurtosis": "normalised 4th moment of the average",
    "fm0": "peak-to-peak over the sum of mesh harmonic amplitudes",
    "fm4": "normalised 4th moment of the difference signal",
    "m6a": "normalised 6th moment of the difference signal",
    "m8a": "normalised 8th moment of the difference signal",
    "na4": "4th moment of the residual over its ensemble-averaged variance squared",
    "nb4": "4th moment of the mesh-band envelope over its ensemble variance squared",
    "energy_ratio": "rms of the difference signal over rms of the regular meshing part",
    "sideband_level": "first-order sidebands of the mesh fundamental over std of the average",
}


#: Warning and alarm limits of each indicator, and where they come from.
#:
#: ``rule``: fixed values.  The moments of the difference signal and of the
#: residual (FM4, M6A, M8A, NA4) of a healthy gear are near those of a normal
#: law, 3, 15 and 105 (Stewart 1977; Martin 1989; Zakrajsek et al. 1993;
#: Lebold et al. 2000, who quote "about 3" for a healthy gearbox); FM4 and NA4
#: warn at 4/3 and alarm at twice 3, M6A and M8A (which scatter more) at 1.5
#: and 3 times their normal-law value (those margins are our choice, not a
#: published number).
#: ``baseline``: a factor times the same indicator of the healthy baseline
#: (the same gearbox without its faults): the rms at 2x (+6 dB) and 10x
#: (+20 dB), the change-from-baseline rule for vibration levels (Randall 2011,
#: "Vibration-based Condition Monitoring", ch. 1: a rise of 6 dB significant,
#: 20 dB serious); the other ratios, which have no published absolute limit,
#: at 1.5x and 2x (our choice).  Without a baseline these give no limit.
LIMITS = {
    "rms": ("baseline", 2.0, 10.0, "baseline x2 (+6 dB) / x10 (+20 dB), Randall 2011"),
    "crest_factor": ("baseline", 1.5, 2.0, "baseline x1.5 / x2 (our margins)"),
    "kurtosis": ("baseline", 1.5, 2.0, "baseline x1.5 / x2 (our margins): the average holds "
                 "mesh harmonics, so it is not ~3 when healthy"),
    "fm0": ("baseline", 1.5, 2.0, "baseline x1.5 / x2 (our margins)"),
    "fm4": ("rule", 4.0, 6.0, "about 3 healthy (normal law; Stewart 1977, Lebold et al. 2000); "
            "4/3 and 2 times 3 (our margins)"),
    "m6a": ("rule", 22.5, 45.0, "15 healthy (normal law; Martin 1989); 1.5 and 3 times 15 "
            "(our margins: higher moments scatter more)"),
    "m8a": ("rule", 157.5, 315.0, "105 healthy (normal law; Martin 1989); 1.5 and 3 times 105 "
            "(our margins: higher moments scatter more)"),
    "na4": ("rule", 4.0, 6.0, "about 3 healthy (normal law; Zakrajsek et al. 1993); 4/3 and 2 times 3 "
            "(our margins)"),
    "nb4": ("baseline", 1.5, 2.0, "baseline x1.5 / x2 (our margins): an envelope is not normal "
            "(of a noise band, Rayleigh: kurtosis 3.25), so no fixed value"),
    "energy_ratio": ("baseline", 1.5, 2.0, "baseline x1.5 / x2 (our margins)"),
    "sideband_level": ("baseline", 1.5, 2.0, "baseline x1.5 / x2 (our margins)"),
}


def indicator_limits(baseline=None):
    """Warning and alarm limit of every indicator, with its source.

    Parameters
    ----------
    baseline : dict, optional
        Indicators of the healthy baseline; without it the ``baseline`` kind of
        `LIMITS` gives no limit (None).

    Returns
    -------
    dict
        name -> {"warning", "alarm" (float or None), "basis" ("rule" or "baseline"), "source"}.
    """
    out = {}
    for name, (basis, w, a, source) in LIMITS.items():
        if basis == "rule":
            lim = (w, a)
        else:
            b = None if baseline is None else baseline.get(name)
            ok = b is not None and np.isfinite(b) and b > 0
            lim = (w * b, a * b) if ok else (None, None)
        out[name] = {"warning": None if lim[0] is None else float(lim[0]),
                     "alarm": None if lim[1] is None else float(lim[1]),
                     "basis": basis, "source": source}
    return out


def limit_status(indicators, limits):
    """"ok", "warning", "alarm" or "unknown" (no limit, or a NaN value) of each indicator."""
    out = {}
    for name, v in indicators.items():
        lim = limits.get(name)
        if lim is None or lim["warning"] is None or v is None or not np.isfinite(v):
            out[name] = "unknown"
        elif v >= lim["alarm"]:
            out[name] = "alarm"
        elif v >= lim["warning"]:
            out[name] = "warning"
        else:
            out[name] = "ok"
    return out


def _centred(v):
    v = np.asarray(v, dtype=float)
    if v.size < 2:
        raise ValueError(f"The signal has {v.size} sample(s); allowed: at least 2.")
    return v - v.mean()


def _moment_ratio(v, order):
    """N^(k-1) sum c^(2k) / (sum c^2)^k for order 2k: the standardised moment."""
    return _moment_ratios(v, (order,))[0]


def _moment_ratios(v, orders):
    """`_moment_ratio` of one signal for several even orders (ascending), sharing c^2."""
    c = _centred(v)
    c2 = c * c
    m2 = np.mean(c2)
    if m2 == 0:
        return [math.nan] * len(orders)
    out = []
    ck, k = c2, 2
    for order in orders:
        while k < order:
            ck = ck * c2
            k += 2
        out.append(float(np.mean(ck) / m2 ** (order // 2)))
    return out


def rms(x):
    """Root mean square. (unit of x)"""
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x)))


def crest_factor(x):
    """Peak absolute value over rms. [-]"""
    x = np.asarray(x, dtype=float)
    r = rms(x)
    return float(np.max(np.abs(x)) / r) if r > 0 else math.nan


def kurtosis(x):
    """Normalised fourth central moment (3 for a Gaussian signal). [-]"""
    return _moment_ratio(x, 4)


def fm4(d):
    """FM4: the kurtosis of the difference signal `d` (Stewart 1977). [-]"""
    return _moment_ratio(d, 4)


def m6a(d):
    """M6A: the normalised sixth moment of the difference signal (Martin 1989). [-]"""
    return _moment_ratio(d, 6)


def m8a(d):
    """M8A: the normalised eighth moment of the difference signal (Martin 1989). [-]"""
    return _moment_ratio(d, 8)


def fm0(x, mesh_order):
    """FM0: peak-to-peak of the average over the sum of its mesh harmonic amplitudes. [-]

    Parameters
    ----------
    x : array_like
        One revolution of the average.
    mesh_order : int
        Teeth on the averaged shaft. [-]
    """
    x = np.asarray(x, dtype=float)
    _, A = order_spectrum(x)
    return _fm0(x, A, mesh_order)


def _fm0(x, A, mesh_order):
    s = float(A[mesh_harmonics(x.size, mesh_order)].sum())
    return float(np.ptp(x) / s) if s > 0 else math.nan


def _ensemble_kurtosis(v, history):
    c = _centred(v)
    variances = [float(np.mean(c * c))]
    for h in history:
        hc = _centred(h)
        variances.append(float(np.mean(hc * hc)))
    mv = float(np.mean(variances))
    c2 = c * c
    return float(np.mean(c2 * c2) / mv ** 2) if mv > 0 else math.nan


def na4(r, history=()):
    """NA4 of a residual signal in a run ensemble (Zakrajsek et al. 1993). [-]

    Parameters
    ----------
    r : array_like
        Residual signal of the current record.
    history : sequence of array_like
        Residual signals of the earlier records of the run (may be empty).

    Notes
    -----
    NA4 = m4(r) / [(1/M) sum_j var(r_j)]^2, j over the M = len(history) + 1
    records including the current one.
    """
    return _ensemble_kurtosis(r, history)


def envelope(x, mesh_order, half_band=None):
    """Envelope of `x` band-passed about the mesh fundamental (orders z - B .. z + B).

    Parameters
    ----------
    x : array_like
        One revolution of the average.
    mesh_order : int
        Teeth on the averaged shaft, z. [-]
    half_band : int, optional
        B; default (z - 1)//2. [-]
    """

    x = np.asarray(x, dtype=float)
    M = x.size
    B = (mesh_order - 1) // 2 if half_band is None else int(half_band)
    lo, hi = max(mesh_order - B, 1), min(mesh_order + B, M // 2 - 1)
    # one revolution sampled M times: "sampling rate" M per revolution, bin k = order k
    return np.abs(band_analytic(x, float(M), float(lo), float(hi + 1)))


def nb4(x, mesh_order, history=(), half_band=None):
    """NB4: NA4's statistic applied to the mesh-band envelope (Zakrajsek et al. 1994). [-]

    Parameters
    ----------
    x : array_like
        One revolution of the current average.
    mesh_order : int
        Teeth on the averaged shaft. [-]
    history : sequence of array_like
        Averages of the earlier records of the run (may be empty).
    """
    E = envelope(x, mesh_order, half_band)
    return _ensemble_kurtosis(E, [envelope(h, mesh_order, half_band) for h in history])


def energy_ratio(x, d):
    """Energy ratio: rms of the difference signal over rms of the regular meshing part. [-]"""
    x = np.asarray(x, dtype=float)
    d = np.asarray(d, dtype=float)
    reg = x - x.mean() - d
    r = rms(reg)
    return float(rms(d) / r) if r > 0 else math.nan


def sideband_level(x, mesh_order):
    """Sideband level factor: first-order sidebands of the mesh fundamental over std(x). [-]"""
    x = np.asarray(x, dtype=float)
    _, A = order_spectrum(x)
    return _sideband_level(x, A, mesh_order)


def _sideband_level(x, A, mesh_order):
    s = float(np.std(x))
    if s == 0 or mesh_order + 1 >= A.size:
        return math.nan
    return float((A[mesh_order - 1] + A[mesh_order + 1]) / s)


def condition_indicators(x, mesh_order, shaft_harmonics=DEFAULT_SHAFT_HARMONICS, history=()):
    """Every indicator of `INDICATORS` for one revolution of an average.

    Parameters
    ----------
    x : array_like
        One revolution of the synchronous average.
    mesh_order : int
        Teeth on the averaged shaft. [-]
    shaft_harmonics : int
        Shaft orders 1..n counted as regular (see `gearcore.diagnostics.tsa`). [-]
    history : sequence of array_like
        Earlier averages of the same run for NA4 and NB4 (may be empty).

    Returns
    -------
    dict
        Indicator name -> value.
    """
    x = np.asarray(x, dtype=float)
    M = x.size
    # one spectrum of the average serves the derived signals, FM0 and the sidebands
    X = np.fft.rfft(x)
    d = x - _keep(x, difference_mask(M, mesh_order, shaft_harmonics), X)
    r = x - _keep(x, regular_mask(M, mesh_order, shaft_harmonics), X)
    A = order_amplitudes(X, M)
    hist_r = [residual_signal(np.asarray(h, dtype=float), mesh_order, shaft_harmonics)
              for h in history]
    d4, d6, d8 = _moment_ratios(d, (4, 6, 8))  # FM4, M6A, M8A
    return {
        "rms": rms(x),
        "crest_factor": crest_factor(x),
        "kurtosis": kurtosis(x),
        "fm0": _fm0(x, A, mesh_order),
        "fm4": d4,
        "m6a": d6,
        "m8a": d8,
        "na4": na4(r, hist_r),
        "nb4": nb4(x, mesh_order, history),
        "energy_ratio": energy_ratio(x, d),
        "sideband_level": _sideband_level(x, A, mesh_order),
    }


# ---------------------------------------------------------------------------
# The whole chain: simulate -> measured-like signal -> TSA -> indicators
# ---------------------------------------------------------------------------

def run_length(params, revolutions, shaft="pinion", tach_shaft="pinion"):
    """Mesh periods a steady run must record to hold `revolutions` complete revolutions. [-]

    (revolutions + 1) revolutions of the averaged shaft plus one of the
    tachometer's shaft and one mesh period: the record starts at any angle.
    """

    return (int(revolutions) + 1) * shaft_teeth(params, shaft) + shaft_teeth(params, tach_shaft) + 1


@dataclass
class Diagnosis:
    """What `diagnose` found: the run, the signals and the indicators."""

    result: object
    measurement: object
    average: object
    ideal: object
    indicators: dict
    baseline: dict | None = None
    options: dict = field(default_factory=dict)

    def limits(self):
        """`indicator_limits` of this diagnosis (its baseline, if any)."""
        return indicator_limits(self.baseline)

    def status(self):
        """`limit_status` of the indicators against `limits`."""
        return limit_status(self.indicators, self.limits())

    def table(self):
        """Rows (name, value, baseline value or None) in `INDICATORS` order."""
        return [(k, self.indicators[k], None if self.baseline is None else self.baseline[k])
                for k in INDICATORS]


def diagnose(params=None, *, revolutions=10, snr_db=20.0, seed=0, shaft="pinion",
             tach_shaft="pinion", housing="default", tones=None, random_level=0.2,
             baseline=False, result=None, max_seconds=60.0):
    """Indicators of the synchronous average of the measured-like signal of a steady run.

    Parameters
    ----------
    params : GearboxParams or dict, optional
        The gearbox (defaults if omitted).  Its ``show_mesh`` is raised when
        the run is too short for `revolutions` (see `run_length`).
    revolutions : int
        Revolutions of `shaft` summed. [-]
    snr_db : float or None
        Sensor noise, see `gearcore.diagnostics.signals.measure`. [dB]
    seed : int
        Seed of the measured-like signal's random parts.
    shaft, tach_shaft : {"pinion", "wheel"}
        Shaft averaged, and shaft carrying the tachometer.
    housing : gearcore.diagnostics.signals.Housing, "default" or None
        Transfer path ("default": `Housing()`; None: none).
    tones : sequence of (order, amplitude), optional
        Non-synchronous tones (default `gearcore.diagnostics.signals.DEFAULT_TONES`).
    random_level : float
        Random structure-borne part relative to the synchronous rms. [-]
    baseline : bool
        Also diagnose the same gearbox without its faults, same seed.
    result : gearcore.Result, optional
        A steady result of `params` to reuse when it is long enough.
    max_seconds : float
        Wall-time limit of each solve. [s]

    Returns
    -------
    Diagnosis
    """

    if params is None:
        p = GearboxParams() if result is None else result.params
    elif isinstance(params, dict):
        p = GearboxParams.from_dict(params)
    else:
        p = params
    if not (isinstance(revolutions, (int, np.integer)) and revolutions >= 1):
        raise ValueError(f"Parameter 'revolutions' = {revolutions!r}; allowed: an integer >= 1.")
    need = run_length(p, revolutions, shaft, tach_shaft)
    reusable = (result is not None and result.meta.get("scenario") == "steady"
                and result.params.show_mesh >= need
                and result.params.copy(show_mesh=p.show_mesh) == p)
    if not reusable:
        p_run = p.copy(show_mesh=max(p.show_mesh, need)) if p.show_mesh < need else p
        result = simulate(p_run, "steady", max_seconds=max_seconds)
    housing = Housing() if housing == "default" else housing
    tones = DEFAULT_TONES if tones is None else tones
    opts = dict(housing=housing, tones=tones, random_level=random_level, snr_db=snr_db, seed=seed,
                tach_shaft=tach_shaft)
    m = measure(result, **opts)
    avg = average(m, shaft, revolutions)
    ideal = average(m, shaft, revolutions, signal="sync")
    ind = condition_indicators(avg.x, avg.teeth)
    base = None
    if baseline:
        pb = result.params.copy(faults=[])
        if pb == result.params:
            base = dict(ind)
        else:
            rb = simulate(pb, "steady", max_seconds=max_seconds)
            base = condition_indicators(average(measure(rb, **opts), shaft, revolutions).x, avg.teeth)
    return Diagnosis(result=result, measurement=m, average=avg, ideal=ideal, indicators=ind,
                     baseline=base, options={**opts, "revolutions": revolutions, "shaft": shaft,
                                             "housing": None if housing is None else vars(housing)})
