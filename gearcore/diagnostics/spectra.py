"""Amplitude spectra of time signals and order spectra of synchronous averages.

Both are single-sided amplitude spectra: a sine of amplitude A shows as a line
of height A.  Lines of interest are labelled:

- ``kxGMF``: the k-th harmonic of the gear mesh frequency;
- ``kxGMF-jxP`` / ``kxGMF+jxW``: its j-th sideband at the pinion (P) or wheel
  (W) rotation frequency;
- ``jxP`` / ``jxW``: shaft orders.

In the order spectrum of a shaft's average the mesh harmonics sit at orders
k*z and their sidebands at k*z +- j (z teeth on that shaft).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import get_window

__all__ = ["Line", "amplitude_spectrum", "order_spectrum", "order_amplitudes", "mesh_lines", "order_lines",
           "line_amplitudes", "strongest", "sideband_cursors", "SHAFT_CODE", "check_signal"]

#: One-letter code of each shaft in line labels.
SHAFT_CODE = {"pinion": "P", "wheel": "W"}


@dataclass(frozen=True)
class Line:
    """A labelled spectral line."""

    #: Frequency [Hz] (or order [-] in an order spectrum).
    at: float
    #: Label such as "2xGMF+1xP".
    label: str
    #: "mesh", "sideband" or "shaft".
    kind: str


def check_signal(x, fs):
    """`x` as a float array, if it is one-dimensional with at least 16 samples and `fs`
    a positive sampling rate [Hz]; ValueError naming what is wrong otherwise."""
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < 16:
        raise ValueError(f"The signal has shape {x.shape}; allowed: one dimension, at least 16 samples.")
    if not (np.isfinite(fs) and fs > 0):
        raise ValueError(f"Parameter 'fs' = {fs!r}; allowed: a positive sampling rate in Hz.")
    return x


def amplitude_spectrum(x, fs, window="hann"):
    """Single-sided amplitude spectrum of a sampled signal.

    Parameters
    ----------
    x : array_like
        Signal, uniformly sampled.
    fs : float
        Sampling rate. [Hz]
    window : str
        A `scipy.signal.get_window` name ("hann", "flattop", "boxcar", ...).

    Returns
    -------
    f : ndarray
        Frequencies 0 .. fs/2. [Hz]
    amplitude : ndarray
        Amplitude, corrected for the window's coherent gain (unit of x).

    Notes
    -----
    A = 2*|X_k|/sum(w) for 0 < k < n/2, |X_k|/sum(w) at 0 and n/2, with X the
    DFT of w*x.  "flattop" reads line heights best between bins; "hann"
    separates close lines better.
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    w = get_window(window, n, fftbins=True)
    X = np.abs(np.fft.rfft(w * x)) / w.sum()
    X[1:(n + 1) // 2] *= 2
    return np.fft.rfftfreq(n, 1.0 / fs), X


def order_spectrum(x):
    """Amplitude per shaft order of one revolution of a synchronous average.

    Parameters
    ----------
    x : array_like
        One revolution, M samples (periodic: no window is needed).

    Returns
    -------
    orders : ndarray
        0 .. M//2. [-]
    amplitude : ndarray
        Amplitude of each order (unit of x).
    """
    x = np.asarray(x, dtype=float)
    M = x.size
    return np.arange(M // 2 + 1, dtype=float), order_amplitudes(np.fft.rfft(x), M)


def order_amplitudes(X, M):
    """Amplitude per order from ``X = numpy.fft.rfft(x)`` of M samples (see `order_spectrum`)."""
    A = np.abs(X) / M
    A[1:(M + 1) // 2] *= 2
    return A


def mesh_lines(f_mesh, shaft_hz, f_max, sidebands=2, shaft_orders=3):
    """Mesh harmonics, their shaft sidebands and shaft orders below `f_max`.

    Parameters
    ----------
    f_mesh : float
        Gear mesh frequency. [Hz]
    shaft_hz : dict
        Rotation frequency of each shaft, e.g. {"pinion": 16.3, "wheel": 5.4}. [Hz]
    f_max : float
        Highest frequency to label. [Hz]
    sidebands : int
        Sidebands j = 1..`sidebands` on each side of every harmonic. [-]
    shaft_orders : int
        Shaft orders j = 1..`shaft_orders` of each shaft. [-]

    Returns
    -------
    list of Line
    """
    lines = []
    for name, fr in shaft_hz.items():
        code = SHAFT_CODE.get(name, name)
        lines += [Line(j * fr, f"{j}x{code}", "shaft") for j in range(1, shaft_orders + 1)
                  if j * fr <= f_max]
    k = 1
    while k * f_mesh <= f_max:
        fm = k * f_mesh
        lines.append(Line(fm, f"{k}xGMF", "mesh"))
        for name, fr in shaft_hz.items():
            code = SHAFT_CODE.get(name, name)
            for j in range(1, sidebands + 1):
                if fm - j * fr > 0:
                    lines.append(Line(fm - j * fr, f"{k}xGMF-{j}x{code}", "sideband"))
                if fm + j * fr <= f_max:
                    lines.append(Line(fm + j * fr, f"{k}xGMF+{j}x{code}", "sideband"))
        k += 1
    return sorted(lines, key=lambda line: line.at)


def order_lines(mesh_order, max_order, shaft="pinion", sidebands=2, shaft_orders=3):
    """The lines of `mesh_lines` for the order spectrum of one shaft's average.

    Parameters
    ----------
    mesh_order : int
        Teeth on the averaged shaft. [-]
    max_order : float
        Highest order to label. [-]
    shaft : {"pinion", "wheel"}
        The averaged shaft (its order is 1). [-]
    """
    return mesh_lines(float(mesh_order), {shaft: 1.0}, max_order, sidebands, shaft_orders)


def line_amplitudes(f, amplitude, lines):
    """Amplitude at the bin nearest each line: list of (line, bin frequency, amplitude)."""
    f = np.asarray(f, dtype=float)
    out = []
    for line in lines:
        k = int(np.argmin(np.abs(f - line.at)))
        out.append((line, float(f[k]), float(amplitude[k])))
    return out


def strongest(amplitudes, count, positions=None, min_gap=0.0):
    """Indices of the `count` largest of `amplitudes` (NaN never), largest first. [-]

    With `positions` (same length) and `min_gap` > 0, a line closer than
    `min_gap` to one already chosen is passed over, so that labels of
    neighbouring lines do not pile up (they stay readable on hover).
    """
    a = np.asarray(amplitudes, dtype=float)
    pos = None if positions is None else np.asarray(positions, dtype=float)
    out = []
    for i in np.argsort(-np.nan_to_num(a, nan=-np.inf), kind="stable"):
        if len(out) >= max(int(count), 0) or not np.isfinite(a[i]):
            break
        if pos is not None and min_gap > 0 and any(abs(pos[i] - pos[j]) < min_gap for j in out):
            continue
        out.append(int(i))
    return out


def sideband_cursors(axis, amplitude, mesh_at, spacing, count, min_bins=1.0):
    """A sideband cursor family: lines at mesh_at + m * spacing, m = -count..count, and their amplitudes.

    Parameters
    ----------
    axis : array_like
        The spectrum's abscissa, uniform: orders [-] or frequencies [Hz].
    amplitude : array_like
        The spectrum on `axis`.
    mesh_at : float
        The mesh harmonic's position, k z (orders) or k f_mesh (Hz).
    spacing : float
        The shaft's rotation on the same axis: 1 order of the averaged shaft,
        1/u of it for the other one, or the shaft frequency in Hz.
    count : int
        Sidebands M on each side. [-]
    min_bins : float
        Spacing, in bins, needed to tell neighbouring lines apart: 1 for the
        order spectrum of a synchronous average (every line on its bin), 2
        for a Hann-windowed spectrum (a line spreads over two bins). [-]

    Returns
    -------
    list of dict
        ``m``, ``at`` (the cursor's position), ``bin`` (the nearest bin's
        position) and ``amplitude``: the largest bin within half a bin of the
        cursor, NaN if the cursor lies outside the axis.  ``resolved`` is False
        when the spacing is under `min_bins` bins (a cursor then reads its
        neighbour's line).
    """
    x = np.asarray(axis, dtype=float)
    A = np.asarray(amplitude, dtype=float)
    if not (isinstance(count, (int, np.integer)) and 0 <= count <= 100):
        raise ValueError(f"Parameter 'count' = {count!r}; allowed: an integer 0 to 100.")
    if not spacing > 0:
        raise ValueError(f"Parameter 'spacing' = {spacing!r}; allowed: a positive number.")
    dx = x[1] - x[0]
    resolved = bool(spacing >= min_bins * dx * (1 - 1e-9))
    out = []
    for m in range(-count, count + 1):
        at = mesh_at + m * spacing
        k = (at - x[0]) / dx
        if k < -0.5 or k > x.size - 0.5:
            out.append({"m": m, "at": float(at), "bin": float("nan"), "amplitude": float("nan"),
                        "resolved": resolved})
            continue
        lo, hi = max(int(np.ceil(k - 0.5)), 0), min(int(np.floor(k + 0.5)), x.size - 1)
        i = lo + int(np.argmax(A[lo:hi + 1]))
        out.append({"m": m, "at": float(at), "bin": float(x[i]), "amplitude": float(A[i]),
                    "resolved": resolved})
    return out
