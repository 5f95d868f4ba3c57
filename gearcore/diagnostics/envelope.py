"""Envelope analysis of a band, and the fast kurtogram that can choose the band.

Plain functions of a uniformly sampled signal ``x`` [any unit] and its sampling
rate ``fs`` [Hz]; numpy and scipy only.

The band is cut from the signal's DFT with an ideal (brick-wall) filter that
keeps only the positive frequencies f_lo <= f < f_hi, doubled: the inverse DFT
of that half-spectrum is the band's analytic signal a(t) (its real part is the
band-passed signal, its imaginary part the Hilbert transform of it), and |a(t)|
is the envelope.  The envelope spectrum is the amplitude spectrum of the
envelope with its mean removed: an amplitude modulation of the band at f_m
shows as a line at f_m.

The fast kurtogram (Antoni 2007) maps the spectral kurtosis of the band's
complex envelope, K = <|c|^4> / <|c|^2>^2 - 2 (0 for Gaussian noise, large for
repeated impulses), over the 1/3-binary tree of bands: level k splits
[0, fs/2] into 2^k equal bands, the level k + 0.6 in between into 3 * 2^(k-1)
(log2 of 1.5 * 2^k is about k + 0.6).
Antoni computes the band signals with a tree of quasi-analytic FIR filters;
here every band is cut from one DFT by the brick-wall filter above (the same
band grid and the same statistic; no transition bands, so a band's kurtosis
does not leak from its neighbours).

Reference: J. Antoni, "Fast computation of the kurtogram for the detection of
transient faults", Mechanical Systems and Signal Processing 21 (2007) 108-124.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .spectra import amplitude_spectrum, check_signal

__all__ = ["band_analytic", "envelope_spectrum", "spectral_kurtosis", "Kurtogram",
           "fast_kurtogram", "kurtogram_levels"]


def _band_bins(n, fs, f_lo, f_hi):
    if not (np.isfinite(f_lo) and np.isfinite(f_hi) and 0 <= f_lo < f_hi):
        raise ValueError(f"Band [{f_lo!r}, {f_hi!r}] Hz; allowed: 0 <= f_lo < f_hi <= fs/2 = {fs / 2:g} Hz.")
    if f_hi > fs / 2 * (1 + 1e-12):
        raise ValueError(f"Band upper edge f_hi = {f_hi:g} Hz; allowed: at most fs/2 = {fs / 2:g} Hz.")
    k0 = int(math.ceil(f_lo * n / fs - 1e-9))
    k1 = int(math.ceil(f_hi * n / fs - 1e-9))
    k0, k1 = max(k0, 1), min(k1, n // 2 + 1)  # DC left out: the envelope of a band has none
    if k1 <= k0:
        raise ValueError(f"Band [{f_lo:g}, {f_hi:g}] Hz holds no DFT bin of this record "
                         f"(bin spacing {fs / n:g} Hz); allowed: a wider band.")
    return k0, k1


def band_analytic(x, fs, f_lo, f_hi):
    """Analytic signal of `x` band-passed to f_lo <= f < f_hi (brick-wall, in the DFT).

    Parameters
    ----------
    x : array_like
        Signal, uniformly sampled. [any unit]
    fs : float
        Sampling rate. [Hz]
    f_lo, f_hi : float
        Band edges, 0 <= f_lo < f_hi <= fs/2. [Hz]

    Returns
    -------
    ndarray of complex
        a(t), same length as `x`: Re a is the band-passed signal, |a| its envelope. [unit of x]
    """
    x = check_signal(x, fs)
    n = x.size
    k0, k1 = _band_bins(n, fs, f_lo, f_hi)
    X = np.fft.fft(x)
    Z = np.zeros(n, dtype=complex)
    Z[k0:k1] = 2.0 * X[k0:k1]
    if n % 2 == 0 and k1 == n // 2 + 1:
        Z[n // 2] = X[n // 2]  # the Nyquist bin is its own mirror
    return np.fft.ifft(Z)


def envelope_spectrum(x, fs, f_lo, f_hi, window="hann"):
    """Amplitude spectrum of the envelope of a band of `x`.

    Parameters
    ----------
    x : array_like
        Signal, uniformly sampled. [any unit]
    fs : float
        Sampling rate. [Hz]
    f_lo, f_hi : float
        Band demodulated. [Hz]
    window : str
        Window of the envelope's spectrum (see `gearcore.diagnostics.spectra.amplitude_spectrum`).

    Returns
    -------
    f : ndarray
        Modulation frequencies 0 .. fs/2. [Hz]
    amplitude : ndarray
        Amplitude of the envelope's components, its mean removed: a band
        ``(1 + m cos(2 pi f_m t)) A cos(2 pi f_c t)`` reads m*A at f_m. [unit of x]
    envelope : ndarray
        The envelope |a(t)|. [unit of x]
    """
    e = np.abs(band_analytic(x, fs, f_lo, f_hi))
    f, A = amplitude_spectrum(e - e.mean(), fs, window)
    return f, A, e


def spectral_kurtosis(c):
    """Kurtosis of a complex envelope, <|c|^4>/<|c|^2>^2 - 2 (0 for complex Gaussian noise). [-]"""
    p = np.abs(np.asarray(c)) ** 2
    m2 = float(np.mean(p))
    return float(np.mean(p * p) / (m2 * m2) - 2.0) if m2 > 0 else math.nan


def kurtogram_levels(max_level):
    """The levels of the 1/3-binary tree up to `max_level`: 0, 1, 1.6, 2, 2.6, ... [-]

    Level k has 2^k bands, level k + 0.6 has 3 * 2^(k-1) bands (k >= 1): level
    1.6 is the three bands between levels 1 and 2.
    """
    out = [(0.0, 1)]
    for k in range(1, int(max_level) + 1):
        out.append((float(k), 2 ** k))
        if k < max_level:
            out.append((k + 0.6, 3 * 2 ** (k - 1)))
    return out


@dataclass(frozen=True)
class Kurtogram:
    """The fast kurtogram of a signal and the band it chooses."""

    #: Level of each row (0, 1, 1.6, 2, ...). [-]
    levels: np.ndarray
    #: Bands of each row. [-]
    bands: np.ndarray
    #: Spectral kurtosis, rows = levels, columns = the finest level's bands; a coarse band
    #: spans the columns it covers. [-]
    kurtosis: np.ndarray
    #: Edges of the columns. [Hz]
    f_edges: np.ndarray
    #: The band of largest kurtosis (f_lo, f_hi). [Hz]
    band: tuple
    #: Its kurtosis. [-]
    best: float
    #: Its level. [-]
    best_level: float


def fast_kurtogram(x, fs, max_level=6, f_min=0.0):
    """Spectral kurtosis over the 1/3-binary tree of bands, and the band where it peaks.

    Parameters
    ----------
    x : array_like
        Signal, uniformly sampled. [any unit]
    fs : float
        Sampling rate. [Hz]
    max_level : int
        Finest level: 2^max_level bands of width fs/2^(max_level+1). 1..12. [-]
    f_min : float
        Bands starting below f_min are not chosen (they are still mapped). [Hz]

    Returns
    -------
    Kurtogram

    Notes
    -----
    Each band's complex envelope is the inverse DFT of the band's bins alone
    (decimated to the band's width); its kurtosis is `spectral_kurtosis`.
    A band of fewer than 8 bins is left NaN (no kurtosis from so few samples).
    """
    x = check_signal(x, fs)
    if not (isinstance(max_level, (int, np.integer)) and 1 <= max_level <= 12):
        raise ValueError(f"Parameter 'max_level' = {max_level!r}; allowed: an integer 1 to 12.")
    n = x.size
    X = np.fft.rfft(x - x.mean())
    nb = X.size
    levels = kurtogram_levels(max_level)
    cols = 3 * 2 ** max_level  # fine enough for every row's band edges
    K = np.full((len(levels), cols), np.nan)
    best = (-np.inf, None, None)
    for i, (lev, bands) in enumerate(levels):
        width = fs / 2 / bands
        for b in range(bands):
            f0, f1 = b * width, (b + 1) * width
            k0 = int(math.ceil(f0 * n / fs - 1e-9))
            k1 = min(int(math.ceil(f1 * n / fs - 1e-9)), nb)
            if b == bands - 1:
                k1 = nb
            if k1 - k0 < 8:
                continue
            kurt = spectral_kurtosis(np.fft.ifft(X[k0:k1]))
            c0, c1 = b * cols // bands, (b + 1) * cols // bands
            K[i, c0:c1] = kurt
            if f0 >= f_min and np.isfinite(kurt) and kurt > best[0]:
                best = (kurt, (f0, f1), lev)
    if best[1] is None:
        raise ValueError(f"No band of the kurtogram has 8 bins or more above f_min = {f_min:g} Hz; "
                         "allowed: a longer record or a lower 'max_level'.")
    return Kurtogram(levels=np.array([lv for lv, _ in levels]), bands=np.array([b for _, b in levels]),
                     kurtosis=K, f_edges=np.linspace(0, fs / 2, cols + 1), band=best[1],
                     best=float(best[0]), best_level=float(best[2]))
