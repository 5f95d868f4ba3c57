"""Synchronous summation (time-synchronous averaging, TSA) in the angle domain.

A tachometer gives the times at which a shaft passes its reference mark.
Between marks the time of every angle is interpolated, the vibration is
resampled at equal angle steps, and the revolutions are averaged: what turns
with the shaft adds up, everything else (other shafts, random vibration,
noise) falls away, random content as 1/sqrt(N) for N revolutions.

From the average three standard derived signals follow (docs/diagnostics.md,
"Synchronous summation"), by removing orders in the average's spectrum:

- regular signal: the mean, the shaft orders 1..`shaft_harmonics` and every
  mesh harmonic k*z (z teeth on the averaged shaft);
- residual signal: the average minus the regular signal;
- difference signal: the residual minus the first-order sidebands k*z +- 1
  (with ``sidebands=1``) of every mesh harmonic.

References
----------
.. [1] S. Braun, "The extraction of periodic waveforms by time domain
   averaging", Acustica 32(2), 69-77, 1975.
.. [2] P. D. McFadden, "A revised model for the extraction of periodic
   waveforms by time domain averaging", Mechanical Systems and Signal
   Processing 1(1), 83-95, 1987.
.. [3] K. R. Fyfe and E. D. S. Munck, "Analysis of computed order tracking",
   Mechanical Systems and Signal Processing 11(2), 187-205, 1997.
.. [4] M. Lebold, K. McClintic, R. Campbell, C. Byington and K. Maynard,
   "Review of vibration analysis methods for gearbox diagnostics and
   prognostics", Proc. 54th Meeting of the Society for Machinery Failure
   Prevention Technology, Virginia Beach, VA, 2000, 623-634.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.interpolate import CubicSpline, PchipInterpolator
from scipy.linalg.lapack import dgtsv

from .signals import _check_shaft

__all__ = [
    "Average", "synchronous_average", "average", "regular_signal", "residual_signal",
    "difference_signal", "order_mask", "regular_mask", "difference_mask", "mesh_harmonics",
    "DEFAULT_SHAFT_HARMONICS", "pchip", "cubic_spline",
]

#: Shaft orders 1..3 count as "the shaft frequency and its harmonics" of the
#: regular signal (our choice; the sources leave the number open).
DEFAULT_SHAFT_HARMONICS = 3


@dataclass
class Average:
    """The synchronous average of one shaft over N revolutions.

    Attributes
    ----------
    angle : ndarray
        Shaft angle of each sample, 0 <= angle < 2*pi. [rad]
    x : ndarray
        The average (same unit as the averaged signal).
    revolutions : int
        Revolutions averaged. [-]
    shaft : str
        "pinion" or "wheel".
    teeth : int
        Teeth on the averaged shaft: the mesh order of its average. [-]
    shaft_hz : float
        Mean rotation frequency over the revolutions averaged. [Hz]
    per_revolution : ndarray
        The N resampled revolutions (rows) before averaging.
    """

    angle: np.ndarray
    x: np.ndarray
    revolutions: int
    shaft: str
    teeth: int
    shaft_hz: float
    per_revolution: np.ndarray

    @property
    def samples_per_rev(self):
        """Samples in one revolution of the average. [-]"""
        return self.x.size

    def regular(self, shaft_harmonics=DEFAULT_SHAFT_HARMONICS):
        """The regular signal (see the module notes)."""
        return regular_signal(self.x, self.teeth, shaft_harmonics)

    def residual(self, shaft_harmonics=DEFAULT_SHAFT_HARMONICS):
        """The residual signal (see the module notes)."""
        return residual_signal(self.x, self.teeth, shaft_harmonics)

    def difference(self, shaft_harmonics=DEFAULT_SHAFT_HARMONICS, sidebands=1):
        """The difference signal (see the module notes)."""
        return difference_signal(self.x, self.teeth, shaft_harmonics, sidebands)


def synchronous_average(t, x, pulses, revolutions=None, samples_per_rev=None, revs_per_pulse=1.0):
    """Angle-domain synchronous average of a sampled signal.

    Parameters
    ----------
    t : array_like
        Sample times, increasing. [s]
    x : array_like
        Signal at `t`.
    pulses : array_like
        Tachometer pulse times, increasing. [s]
    revolutions : int, optional
        Revolutions to average; the last ones before the final pulse are taken.
        Default: every complete revolution between the first and last pulse.
    samples_per_rev : int, optional
        Angle samples per revolution; default: the mean number of time samples
        per revolution, rounded.
    revs_per_pulse : float
        Revolutions of the averaged shaft between two pulses (1 when the
        tachometer is on that shaft; z_tach/z_avg through a gear pair). [-]

    Returns
    -------
    angle : ndarray
        0 .. 2*pi*(1 - 1/M). [rad]
    mean : ndarray
        The average over the revolutions.
    per_revolution : ndarray (N, M)
        Each revolution resampled.

    Notes
    -----
    Pulse k marks revolution count c_k = k*revs_per_pulse.  The time of any
    count c is a monotone piecewise-cubic (PCHIP) interpolation of (c_k, t_k),
    so the speed may change smoothly from one revolution to the next (computed
    order tracking after Fyfe and Munck [3]).  Revolution j is sampled at
    c = j + m/M, m = 0..M-1, and the signal at those times by a cubic spline
    through the samples.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    pulses = np.asarray(pulses, dtype=float)
    if pulses.size < 2:
        raise ValueError(f"The tachometer shows {pulses.size} pulse(s); allowed: at least 2 "
                         "(one revolution between them). Record a longer run.")
    if not revs_per_pulse > 0:
        raise ValueError(f"Parameter 'revs_per_pulse' = {revs_per_pulse!r}; allowed: > 0.")
    counts = np.arange(pulses.size) * float(revs_per_pulse)
    first, last = math.ceil(counts[0] - 1e-9), math.floor(counts[-1] + 1e-9)
    available = last - first
    if available < 1:
        raise ValueError("The tachometer spans less than one revolution of the averaged shaft; "
                         "record a longer run.")
    if revolutions is None:
        revolutions = available
    if not (isinstance(revolutions, (int, np.integer)) and 1 <= revolutions <= available):
        raise ValueError(f"Parameter 'revolutions' = {revolutions!r}; allowed: an integer from 1 to "
                         f"{available} (the complete revolutions recorded).")
    rev_time = (lambda c: pchip(counts, pulses, c)) if counts.size > 2 else (
        lambda c: np.interp(c, counts, pulses))
    if samples_per_rev is None:
        samples_per_rev = int(round((pulses[-1] - pulses[0]) / (counts[-1] - counts[0])
                                    / np.mean(np.diff(t))))
    M = int(samples_per_rev)
    if M < 8:
        raise ValueError(f"Parameter 'samples_per_rev' = {samples_per_rev!r}; allowed: at least 8.")
    j0 = last - revolutions
    c = (j0 + np.arange(revolutions)[:, None]) + np.arange(M)[None, :] / M
    times = rev_time(c.ravel())
    if times[0] < t[0] or times[-1] > t[-1]:
        raise ValueError("The tachometer pulses lie outside the signal's time span.")
    lo = max(int(np.searchsorted(t, times[0])) - 4, 0)
    hi = min(int(np.searchsorted(t, times[-1])) + 4, t.size)
    per_rev = cubic_spline(t[lo:hi], x[lo:hi], times).reshape(revolutions, M)
    angle = 2 * math.pi * np.arange(M) / M
    return angle, per_rev.mean(axis=0), per_rev


# ---------------------------------------------------------------------------
# The two interpolants of the angle-domain resampling
# ---------------------------------------------------------------------------
# scipy's CubicSpline and PchipInterpolator, computed with their own formulas (and,
# for the spline, the same LAPACK tridiagonal solve), so the values are theirs; called
# once per average, their input checks and object set-up cost several times the
# arithmetic on these small arrays.

def _hermite_eval(x, y, d, xi):
    """Piecewise cubic Hermite through (x, y) with slopes d, evaluated at xi.

    The power-basis coefficients of scipy's CubicHermiteSpline on each interval,
    evaluated as its PPoly does: interval i with x[i] <= xi < x[i+1] (the last
    one closed, extrapolation from the end intervals) and
    c3 + c2*s + c1*s^2 + c0*s^3, s = xi - x[i].
    """
    dx = np.diff(x)
    slope = np.diff(y) / dx
    t = (d[:-1] + d[1:] - 2 * slope) / dx
    i = np.clip(np.searchsorted(x, xi, side="right") - 1, 0, x.size - 2)
    s = xi - x[i]
    c0 = (t / dx)[i]
    c1 = ((slope - d[:-1]) / dx - t)[i]
    s2 = s * s
    return y[:-1][i] + d[:-1][i] * s + c1 * s2 + c0 * (s2 * s)


def pchip(x, y, xi):
    """Monotone piecewise-cubic (PCHIP) interpolation, as scipy's `PchipInterpolator`.

    Parameters
    ----------
    x : ndarray
        Increasing abscissae, at least 3.
    y : ndarray
        Values at x.
    xi : ndarray
        Where to evaluate.

    Notes
    -----
    Slopes by Fritsch and Butland's weighted harmonic mean inside, zero where the
    secants change sign, and Moler's shape-preserving three-point formula at the
    ends (scipy's ``_find_derivatives``).
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.size < 3:
        return PchipInterpolator(x, y)(xi)
    hk = x[1:] - x[:-1]
    mk = (y[1:] - y[:-1]) / hk
    smk = np.sign(mk)
    condition = (smk[1:] != smk[:-1]) | (mk[1:] == 0) | (mk[:-1] == 0)
    w1 = 2 * hk[1:] + hk[:-1]
    w2 = hk[1:] + 2 * hk[:-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        whmean = (w1 / mk[:-1] + w2 / mk[1:]) / (w1 + w2)
    d = np.zeros_like(y)
    d[1:-1][~condition] = 1.0 / whmean[~condition]
    d[0] = _pchip_edge(hk[0], hk[1], mk[0], mk[1])
    d[-1] = _pchip_edge(hk[-1], hk[-2], mk[-1], mk[-2])
    return _hermite_eval(x, y, d, np.asarray(xi, dtype=float))


def _pchip_edge(h0, h1, m0, m1):
    # one-sided three-point estimate of the end slope, kept shape-preserving
    d = ((2 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
    if np.sign(d) != np.sign(m0):
        return 0.0
    if np.sign(m0) != np.sign(m1) and abs(d) > 3.0 * abs(m0):
        return 3.0 * m0
    return d


def cubic_spline(x, y, xi):
    """Cubic spline with not-a-knot ends through (x, y), at xi: scipy's `CubicSpline`.

    Parameters
    ----------
    x : ndarray
        Increasing abscissae.
    y : ndarray
        Values at x.
    xi : ndarray
        Where to evaluate.

    Notes
    -----
    The slopes solve scipy's tridiagonal system (continuity of the second
    derivative inside, continuity of the third across the second and the
    last-but-one knot) with the same LAPACK solver (gtsv).
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    n = x.size
    if n < 4:
        return CubicSpline(x, y)(xi)
    dx = np.diff(x)
    slope = np.diff(y) / dx
    # the tridiagonal system: sub-diagonal dl, diagonal dd, super-diagonal du
    dl = np.empty(n - 1)
    dd = np.empty(n)
    du = np.empty(n - 1)
    b = np.empty(n)
    dd[1:-1] = 2 * (dx[:-1] + dx[1:])
    du[1:] = dx[:-1]
    dl[:-1] = dx[1:]
    b[1:-1] = 3 * (dx[1:] * slope[:-1] + dx[:-1] * slope[1:])
    dd[0] = dx[1]
    du[0] = x[2] - x[0]
    d = x[2] - x[0]
    b[0] = ((dx[0] + 2 * d) * dx[1] * slope[0] + dx[0] ** 2 * slope[1]) / d
    dd[-1] = dx[-2]
    dl[-1] = x[-1] - x[-3]
    d = x[-1] - x[-3]
    b[-1] = (dx[-1] ** 2 * slope[-2] + (2 * d + dx[-1]) * dx[-2] * slope[-1]) / d
    # LAPACK's gtsv, which solve_banded calls for one band each side
    *_, s, info = dgtsv(dl, dd, du, b.reshape(n, 1), 1, 1, 1, 1)
    if info > 0:
        raise np.linalg.LinAlgError("singular matrix")
    return _hermite_eval(x, y, s.reshape(n), np.asarray(xi, dtype=float))


def average(measurement, shaft="pinion", revolutions=None, samples_per_rev=None, signal="x"):
    """Synchronous average of a `gearcore.diagnostics.signals.Measurement` over one shaft.

    Parameters
    ----------
    measurement : gearcore.diagnostics.signals.Measurement
    shaft : {"pinion", "wheel"}
        Shaft to average over; its revolutions come from the tachometer
        through the tooth ratio when the tachometer sits on the other shaft.
    revolutions : int, optional
        Revolutions to average (the last ones recorded); default all.
    samples_per_rev : int, optional
        Angle samples per revolution; default as many as time samples.
    signal : str
        "x" (the measured-like signal) or one of the parts: "sync" (the clean
        housing signal), "tones", "random", "noise".

    Returns
    -------
    Average
    """
    _check_shaft(shaft)
    m = measurement
    x = m.x if signal == "x" else m.parts.get(signal)
    if x is None:
        raise ValueError(f"Unknown signal {signal!r}; allowed: x, {', '.join(m.parts)}.")
    z_tach, z_avg = m.teeth[m.tach_shaft], m.teeth[shaft]
    ratio = z_tach / z_avg  # revolutions of the averaged shaft per tachometer revolution
    angle, mean, per_rev = synchronous_average(m.t, x, m.pulses, revolutions, samples_per_rev,
                                               revs_per_pulse=ratio)
    n = per_rev.shape[0]
    return Average(angle=angle, x=mean, revolutions=n, shaft=shaft, teeth=int(z_avg),
                   shaft_hz=m.shaft_hz[shaft], per_revolution=per_rev)


def mesh_harmonics(M, mesh_order):
    """Mesh harmonic orders k*z (k >= 1) up to M//2, the last order of M samples. [-]"""
    if mesh_order < 1:
        raise ValueError(f"Parameter 'mesh_order' = {mesh_order!r}; allowed: an integer >= 1.")
    return np.arange(mesh_order, M // 2 + 1, mesh_order)


def order_mask(M, orders):
    """Boolean mask over the ``rfft`` bins 0..M//2 of the given integer orders."""
    mask = np.zeros(M // 2 + 1, dtype=bool)
    orders = np.asarray(list(orders), dtype=int)
    orders = orders[(orders >= 0) & (orders <= M // 2)]
    mask[orders] = True
    return mask


def _keep(x, mask, X=None):
    """x with only the rfft bins of `mask` kept (X: its rfft, if already known)."""
    X = np.fft.rfft(x) if X is None else X
    return np.fft.irfft(np.where(mask, X, 0.0), n=x.size)


def _regular_orders(M, mesh_order, shaft_harmonics):
    return [0, *range(1, int(shaft_harmonics) + 1), *mesh_harmonics(M, mesh_order)]


@lru_cache(maxsize=64)
def regular_mask(M, mesh_order, shaft_harmonics=DEFAULT_SHAFT_HARMONICS):
    """rfft bins of the regular signal of M samples (read-only; the same for every average)."""
    mask = order_mask(M, _regular_orders(M, mesh_order, shaft_harmonics))
    mask.flags.writeable = False
    return mask


@lru_cache(maxsize=64)
def difference_mask(M, mesh_order, shaft_harmonics=DEFAULT_SHAFT_HARMONICS, sidebands=1):
    """rfft bins removed from the difference signal of M samples (read-only)."""
    orders = _regular_orders(M, mesh_order, shaft_harmonics)
    for h in mesh_harmonics(M, mesh_order):
        for s in range(1, int(sidebands) + 1):
            orders += [h - s, h + s]
    mask = order_mask(M, orders)
    mask.flags.writeable = False
    return mask


def regular_signal(x, mesh_order, shaft_harmonics=DEFAULT_SHAFT_HARMONICS):
    """The regular signal: mean, shaft orders 1..`shaft_harmonics`, all mesh harmonics.

    Parameters
    ----------
    x : array_like
        One revolution of a synchronous average, M samples.
    mesh_order : int
        Teeth on the averaged shaft (the mesh frequency in shaft orders). [-]
    shaft_harmonics : int
        Highest shaft order counted as regular. [-]
    """
    x = np.asarray(x, dtype=float)
    return _keep(x, regular_mask(x.size, mesh_order, shaft_harmonics))


def residual_signal(x, mesh_order, shaft_harmonics=DEFAULT_SHAFT_HARMONICS):
    """The residual signal: the average minus its regular signal (sidebands kept)."""
    x = np.asarray(x, dtype=float)
    return x - regular_signal(x, mesh_order, shaft_harmonics)


def difference_signal(x, mesh_order, shaft_harmonics=DEFAULT_SHAFT_HARMONICS, sidebands=1):
    """The difference signal: the residual minus sidebands k*z +- 1..`sidebands`.

    With the default ``sidebands=1`` this is the average with the regular
    meshing components removed (shaft orders, mesh harmonics and their
    first-order sidebands), the input of FM4, M6A and M8A.
    """
    x = np.asarray(x, dtype=float)
    return x - _keep(x, difference_mask(x.size, mesh_order, shaft_harmonics, sidebands))
