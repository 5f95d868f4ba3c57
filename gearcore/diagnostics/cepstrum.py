"""Real cepstrum, rahmonics of a shaft, and cepstral editing (liftering) of a shaft's family.

Plain functions of a uniformly sampled signal ``x`` and its sampling rate ``fs``
[Hz] (checked by `gearcore.diagnostics.spectra.check_signal`); numpy only.

The real cepstrum is the inverse DFT of the log amplitude spectrum,

    c(q) = IDFT[ ln |X(f)| ],   q = k / fs  (quefrency, seconds),

so a family of lines spaced by f_s in the spectrum (harmonics or sidebands of
a shaft turning at f_s) becomes a series of peaks, the rahmonics, at
q = j / f_s, j = 1, 2, ...  Divided by the shaft's period, the quefrency reads
in revolutions of that shaft: the pinion's family peaks at 1, 2, 3
revolutions of the pinion, the wheel's at u, 2u, ... pinion revolutions.

Liftering sets the cepstrum to zero in a narrow window about every rahmonic of
one shaft (a comb lifter) and returns to the spectrum, exp(DFT[c_edited]):
the shaft's family of lines is flattened into the spectrum's floor and what
does not belong to it is left.  The record is taken as it is (no window), so
that lines on exact bins keep their spacing in the log spectrum.

Reference: R. B. Randall, "Vibration-based Condition Monitoring", Wiley 2011,
chapter 3.7 (cepstrum) and 5.6 (cepstral editing).
"""

from __future__ import annotations

import numpy as np

from .spectra import check_signal

__all__ = ["real_cepstrum", "rahmonics", "rahmonic_values", "comb_lifter", "lifter_spectrum"]

#: Floor added to |X| before the logarithm, relative to max |X|. [-]
LOG_FLOOR = 1e-12


def _log_spectrum(x):
    X = np.abs(np.fft.rfft(x - x.mean()))
    return np.log(X + LOG_FLOOR * max(float(X.max()), 1e-300))


def real_cepstrum(x, fs):
    """Real cepstrum of `x`.

    Parameters
    ----------
    x : array_like
        Signal, uniformly sampled (mean removed here). [any unit]
    fs : float
        Sampling rate. [Hz]

    Returns
    -------
    q : ndarray
        Quefrency 0 .. n/(2 fs). [s]
    c : ndarray
        Real cepstrum at those quefrencies. [-]
    """
    x = check_signal(x, fs)
    n = x.size
    c = np.fft.irfft(_log_spectrum(x), n)
    m = n // 2 + 1
    return np.arange(m) / fs, c[:m]


def rahmonics(shaft_hz, q_max, count=None):
    """Quefrencies j / f_s of a shaft's rahmonics up to `q_max` (or the first `count`). [s]

    Parameters
    ----------
    shaft_hz : float
        Rotation frequency of the shaft. [Hz]
    q_max : float
        Largest quefrency. [s]
    count : int, optional
        At most this many.
    """
    if not shaft_hz > 0:
        raise ValueError(f"Parameter 'shaft_hz' = {shaft_hz!r}; allowed: a positive frequency in Hz.")
    j = np.arange(1, int(np.floor(q_max * shaft_hz + 1e-9)) + 1)
    if count is not None:
        j = j[:count]
    return j / shaft_hz


def rahmonic_values(q, c, shaft_hz, count=5, tol=2):
    """The cepstrum's largest value within `tol` samples of each rahmonic of a shaft.

    Returns a list of (j, quefrency [s], value [-]) for j = 1..count.
    """
    q = np.asarray(q)
    dq = q[1] - q[0]
    out = []
    for j, qj in enumerate(rahmonics(shaft_hz, q[-1], count), start=1):
        k = int(round(qj / dq))
        lo, hi = max(k - tol, 1), min(k + tol + 1, q.size)
        i = lo + int(np.argmax(c[lo:hi]))
        out.append((j, float(q[i]), float(c[i])))
    return out


def comb_lifter(n, fs, shaft_hz, half_width=None, count=None):
    """Mask over the n-point cepstrum: 0 about every rahmonic j/f_s (both halves), 1 elsewhere.

    Parameters
    ----------
    n : int
        Record length. [-]
    fs : float
        Sampling rate. [Hz]
    shaft_hz : float
        Rotation frequency of the shaft whose family is removed. [Hz]
    half_width : int, optional
        Samples zeroed on each side of a rahmonic; default 1 % of the period, at least 2. [-]
    count : int, optional
        Rahmonics removed (default: all up to n/(2 fs)).
    """
    period = fs / shaft_hz  # in samples
    hw = max(2, int(round(0.01 * period))) if half_width is None else int(half_width)
    mask = np.ones(n)
    for qj in rahmonics(shaft_hz, n / (2 * fs), count):
        k = int(round(qj * fs))
        lo, hi = max(k - hw, 1), min(k + hw + 1, n // 2 + 1)
        mask[lo:hi] = 0.0
        mask[n - hi + 1:n - lo + 1] = 0.0  # the mirror half (real cepstrum is even)
    return mask


def lifter_spectrum(x, fs, shaft_hz, half_width=None, count=None):
    """The amplitude spectrum of `x` with one shaft's rahmonic family liftered out.

    Parameters
    ----------
    x : array_like
        Signal, uniformly sampled. [any unit]
    fs : float
        Sampling rate. [Hz]
    shaft_hz : float
        Rotation frequency of the shaft removed. [Hz]
    half_width, count :
        See `comb_lifter`.

    Returns
    -------
    f : ndarray
        Frequencies 0 .. fs/2. [Hz]
    before : ndarray
        |X(f)| scaled to single-sided amplitude (no window). [unit of x]
    after : ndarray
        exp(DFT[lifter * c]) on the same scale. [unit of x]
    """
    x = check_signal(x, fs)
    n = x.size
    L = _log_spectrum(x)
    c = np.fft.irfft(L, n)
    L2 = np.fft.rfft(c * comb_lifter(n, fs, shaft_hz, half_width, count)).real
    scale = np.full(L.size, 2.0 / n)
    scale[0] = 1.0 / n
    if n % 2 == 0:
        scale[-1] = 1.0 / n
    return np.fft.rfftfreq(n, 1.0 / fs), np.exp(L) * scale, np.exp(L2) * scale
