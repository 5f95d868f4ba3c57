"""The analyst's views as data: what the Diagnostics tab and ``gearcore diagnose`` show.

Functions here gather the signal-processing functions of `gearcore.diagnostics.spectra`,
`gearcore.diagnostics.envelope`, `gearcore.diagnostics.cepstrum` and
`gearcore.diagnostics.runup` for one signal and one speed, and return plain dicts of
numbers and arrays.  The ``*_job``
functions take plain arguments and run in the dashboard's worker processes
(this module imports neither panel nor bokeh).
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..model.params import GearboxParams
from ..model.simulate import simulate
from .cepstrum import rahmonic_values, real_cepstrum
from .envelope import envelope_spectrum, fast_kurtogram
from .indicators import diagnose
from .runup import (campbell_crossings, frame_speeds, order_map, spectrogram, speed_from_angle,
                    speed_map)
from .signals import measure, shaft_angle

__all__ = ["diagnose_job", "diagnose_views_job", "envelope_view", "cepstrum_view", "runup_views", "runup_job",
           "DEFAULT_HARMONICS", "RUNUP_NPERSEG", "RUNUP_HOP", "MAP_NPERSEG", "MAP_HOP"]

#: Mesh harmonics drawn and searched for crossings by default. [-]
DEFAULT_HARMONICS = 10
#: Frame length and step of the full run's spectrogram at the model's sampling rates. [-]
RUNUP_NPERSEG = 2048
RUNUP_HOP = 512
#: Frame length and step of the maps against speed: shorter frames, as the speed changes
#: by about 200 rpm in 50 ms of the run-up, and a small step, so that every speed bin
#: holds frames (the run-up to 1000 rpm takes 0.3 s). [-]
MAP_NPERSEG = 1024
MAP_HOP = 32


def diagnose_job(params, revolutions, snr_db, seed, shaft):
    """`gearcore.diagnostics.indicators.diagnose` with a healthy baseline, from plain arguments."""

    return diagnose(GearboxParams.from_dict(params), revolutions=revolutions, snr_db=snr_db,
                    seed=seed, shaft=shaft, baseline=True)


def diagnose_views_job(params, revolutions, snr_db, seed, shaft):
    """`diagnose_job`, and the kurtogram and cepstrum of its housing signal.

    Returns
    -------
    (Diagnosis, dict)
        The dict holds ``kurtogram`` (`gearcore.diagnostics.envelope.Kurtogram`) and
        ``cepstrum`` (`cepstrum_view`) of the measurement's signal.
    """
    d = diagnose_job(params, revolutions, snr_db, seed, shaft)
    m = d.measurement
    return d, {"kurtogram": fast_kurtogram(m.x, m.fs), "cepstrum": cepstrum_view(m.x, m.fs, m.shaft_hz)}


def _peaks(f, A, count, f_min=0.0):
    """The `count` largest local maxima of A (f > f_min), largest first: list of (f, A)."""
    A = np.asarray(A)
    i = np.flatnonzero((A[1:-1] > A[:-2]) & (A[1:-1] >= A[2:])) + 1
    i = i[f[i] > f_min]
    i = i[np.argsort(-A[i])][:count]
    return [(float(f[k]), float(A[k])) for k in i]


def envelope_view(x, fs, shaft_hz, band=None, max_level=6, peaks=5):
    """Envelope spectrum of a band of `x`: the band given, or the kurtogram's.

    Parameters
    ----------
    x : array_like
        Signal, uniformly sampled. [any unit]
    fs : float
        Sampling rate. [Hz]
    shaft_hz : float
        Rotation frequency of the reference shaft (orders are f / shaft_hz). [Hz]
    band : (float, float), optional
        (f_lo, f_hi) [Hz]; None: the band of largest spectral kurtosis (`fast_kurtogram`).
    max_level : int
        Finest level of the kurtogram. [-]
    peaks : int
        Strongest envelope lines listed. [-]

    Returns
    -------
    dict
        ``band_hz``, ``band_from`` ("kurtogram" or "user"), ``kurtosis`` (of the
        band's complex envelope, when from the kurtogram), ``kurtogram``, ``f``
        [Hz], ``amplitude`` [unit of x], ``peaks`` (frequency_hz, order, amplitude).
    """
    kg = None
    if band is None:
        kg = fast_kurtogram(x, fs, max_level=max_level)
        band = kg.band
    f_lo, f_hi = float(band[0]), float(band[1])
    f, A, _ = envelope_spectrum(x, fs, f_lo, f_hi)
    return {
        "band_hz": [f_lo, f_hi], "band_from": "kurtogram" if kg is not None else "user",
        "kurtosis": None if kg is None else kg.best, "kurtogram": kg, "f": f, "amplitude": A,
        "peaks": [{"frequency_hz": fp, "order": fp / shaft_hz, "amplitude": ap}
                  for fp, ap in _peaks(f, A, peaks, f_min=0.25 * shaft_hz)],
    }


def cepstrum_view(x, fs, shaft_hz, count=5):
    """Real cepstrum of `x`, quefrency in revolutions of each shaft, and its rahmonics.

    Parameters
    ----------
    x : array_like
        Signal, uniformly sampled. [any unit]
    fs : float
        Sampling rate. [Hz]
    shaft_hz : dict
        Rotation frequency of each shaft, e.g. {"pinion": 16.3, "wheel": 5.4}. [Hz]
    count : int
        Rahmonics listed per shaft. [-]

    Returns
    -------
    dict
        ``q`` [s], ``c`` [-], ``rahmonics``: shaft -> list of {"j", "revolutions"
        (of that shaft), "quefrency_s", "value"}.
    """
    q, c = real_cepstrum(x, fs)
    rah = {}
    for name, fr in shaft_hz.items():
        rah[name] = [{"j": j, "revolutions": float(qj * fr), "quefrency_s": qj, "value": v}
                     for j, qj, v in rahmonic_values(q, c, fr, count)
                     if qj <= q[-1]]
    return {"q": q, "c": c, "rahmonics": rah}


def runup_views(x, fs, t, speed_hz, runup, max_order=200.0, f_max=None, speed_bins=60,
                nperseg=RUNUP_NPERSEG, hop=RUNUP_HOP, map_nperseg=MAP_NPERSEG, map_hop=MAP_HOP):
    """Spectrogram of the whole record, order map and speed map of its run-up.

    Parameters
    ----------
    x : array_like
        Signal of the whole run, uniformly sampled. [any unit]
    fs : float
        Sampling rate. [Hz]
    t : array_like
        Sample times. [s]
    speed_hz : array_like
        Rotation frequency of the reference shaft at every sample. [Hz]
    runup : array_like of bool
        The samples of the run-up (the maps against speed use only these).
    max_order : float
        Highest order of the order map. [-]
    f_max : float, optional
        Highest frequency of the spectrogram and the speed map (default fs/2). [Hz]
    speed_bins : int
        Bins of the speed axis, from 0 to the run-up's largest speed. [-]
    nperseg, hop : int
        Frame length and step of the spectrogram (see `gearcore.diagnostics.runup.spectrogram`). [-]
    map_nperseg, map_hop : int
        The same for the order map and the speed map. [-]

    Returns
    -------
    dict of arrays
        ``t``, ``f``, ``spectrogram`` (whole run); ``speed_edges`` [Hz],
        ``orders``, ``order_map``; ``f_map``, ``speed_map`` (run-up only).
    """
    x = np.asarray(x, dtype=float)
    f_max = fs / 2 if f_max is None else min(float(f_max), fs / 2)
    tt, f, S = spectrogram(x, fs, nperseg, hop)
    keep = f <= f_max
    ru = np.flatnonzero(np.asarray(runup))
    if ru.size < nperseg:
        raise ValueError(f"The run-up has {ru.size} samples; allowed: at least nperseg = {nperseg}.")
    xr, sr = x[ru[0]:ru[-1] + 1], np.asarray(speed_hz)[ru[0]:ru[-1] + 1]
    spec_r = spectrogram(xr, fs, map_nperseg, map_hop)
    top = float(np.max(frame_speeds(sr, fs, spec_r[0], map_nperseg)))
    edges = np.linspace(0.0, top * (1 + 1e-9), int(speed_bins) + 1)
    _, orders, Mo = order_map(xr, fs, sr, max_order, 0.25, edges, spec=spec_r)
    _, f_map, Mf = speed_map(xr, fs, sr, f_max, edges, spec=spec_r)
    return {"t": tt + float(np.asarray(t)[0]), "f": f[keep], "spectrogram": S[keep],
            "speed_edges": edges, "orders": orders, "order_map": Mo, "f_map": f_map, "speed_map": Mf}


def runup_job(params, snr_db=20.0, seed=0, harmonics=DEFAULT_HARMONICS, f_max=None,
              max_order=None):
    """The full run of `params`, its housing signal, and the run-up views (for a worker).

    Parameters
    ----------
    params : dict
        `GearboxParams.to_dict()`.
    snr_db : float
        Sensor noise of the housing signal. [dB]
    seed : int
        Seed of the housing signal's random parts.
    harmonics : int
        Mesh harmonics k of the Campbell diagram. [-]
    f_max : float, optional
        Highest frequency shown (default max(1.25 * the largest natural frequency,
        (harmonics + 0.5) * f_mesh), at most fs/2). [Hz]
    max_order : float, optional
        Highest order of the order map (default f_max over the operating speed). [-]

    Returns
    -------
    dict
        `runup_views`' arrays (float32 maps in dB re 1 m/s^2, floor -80 dB) plus
        ``crossings`` (`gearcore.diagnostics.runup.campbell_crossings`), ``natural_hz``,
        ``mesh_mode``, ``speed_op_hz`` (the pinion's operating speed), ``z1``,
        ``kd_peak`` (speed [Hz] and K_d of the run-up's largest K_d), ``kd_speed``
        (K_d's largest value in each speed bin of the run-up; the speed is the
        mean over MAP_NPERSEG samples about each sample), ``samples``,
        ``seconds`` (the time the views took, solve and signal excluded).
    """

    p = GearboxParams.from_dict(params)
    r = simulate(p, "full")
    m = measure(r, snr_db=snr_db, seed=seed)
    meta = r.meta
    fn = np.asarray(meta["natural_frequencies_hz"], dtype=float)
    speed_op = meta["w_op"] / (2 * math.pi)
    if f_max is None:
        f_max = max(1.25 * float(fn.max()), (harmonics + 0.5) * meta["f_mesh"])
    f_max = min(float(f_max), m.fs / 2)
    if max_order is None:
        max_order = f_max / speed_op
    t0 = time.perf_counter()
    speed = speed_from_angle(r.t, shaft_angle(r, "pinion"))
    runup = r.period == 1
    v = runup_views(m.x, m.fs, r.t, speed, runup, max_order=max_order, f_max=f_max)
    seconds = time.perf_counter() - t0
    out = {k: (_db(a) if k in ("spectrogram", "order_map", "speed_map") else a) for k, a in v.items()}
    kd = np.asarray(r.Kd)[runup]
    # the speed averaged over a map frame, as the maps read it (not the instantaneous ripple)
    sp = frame_speeds(speed[runup], m.fs, np.arange(int(runup.sum())) / m.fs, MAP_NPERSEG)
    i = int(np.nanargmax(kd))
    edges = v["speed_edges"]
    b = np.clip(np.searchsorted(edges, sp, side="right") - 1, 0, edges.size - 2)
    kd_speed = np.full(edges.size - 1, np.nan)
    np.fmax.at(kd_speed, b, kd)
    out.update({
        "crossings": campbell_crossings(fn, p.z1, harmonics, speed_op),
        "natural_hz": fn, "mesh_mode": int(meta["mesh_mode"]), "speed_op_hz": speed_op,
        "z1": int(p.z1), "harmonics": int(harmonics), "f_max": f_max, "fs": m.fs,
        "kd_peak": {"speed_hz": float(sp[i]), "Kd": float(kd[i])}, "kd_speed": kd_speed,
        "samples": int(len(r)), "seconds": seconds,
    })
    return out


def _db(A, floor=-80.0):
    """20 log10(A / 1 unit), NaN kept, floored, as float32."""
    with np.errstate(divide="ignore", invalid="ignore"):
        d = 20 * np.log10(np.asarray(A, dtype=float))
    return np.where(np.isnan(d), np.nan, np.maximum(d, floor)).astype(np.float32)
