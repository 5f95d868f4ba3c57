"""The run-up: spectrogram, order map, speed map and Campbell diagram of a signal and a speed.

Plain functions of a uniformly sampled signal ``x`` [any unit], its sampling
rate ``fs`` [Hz] and the shaft's rotation frequency at every sample
``speed_hz`` [rev/s = Hz] (from a simulated shaft angle, `speed_from_angle`,
or from a tachometer, `speed_from_tach`); numpy and scipy only.

- `spectrogram`: short-time amplitude spectra (scipy.signal.ShortTimeFFT),
  single-sided, a sine of amplitude A reads A.
- `order_map`: the same frames with each frame's frequency axis divided by
  the frame's mean shaft speed, read on a common order grid (order = f / f_s),
  and the frames gathered in bins of speed (the largest amplitude of the frames
  in each bin).  The order resolution of a frame is its bin spacing fs/nperseg
  over the speed: coarse at low speed.
- `speed_map`: frequency against speed, the same bins: the background of the
  Campbell diagram.
- `campbell_crossings`: where the mesh-order lines k z f_s cross the natural
  frequencies: f_s = f_n / (k z).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import ShortTimeFFT, get_window

__all__ = ["spectrogram", "speed_from_angle", "speed_from_tach", "frame_speeds", "order_map",
           "speed_map", "campbell_crossings", "campbell_lines"]


def _check(x, fs, nperseg):
    x = np.asarray(x, dtype=float)
    if not (np.isfinite(fs) and fs > 0):
        raise ValueError(f"Parameter 'fs' = {fs!r}; allowed: a positive sampling rate in Hz.")
    if not (isinstance(nperseg, (int, np.integer)) and 16 <= nperseg):
        raise ValueError(f"Parameter 'nperseg' = {nperseg!r}; allowed: an integer >= 16.")
    if x.ndim != 1 or x.size < nperseg:
        raise ValueError(f"The signal has {x.size} samples; allowed: at least nperseg = {nperseg}.")
    return x


def spectrogram(x, fs, nperseg=2048, hop=None, window="hann"):
    """Short-time single-sided amplitude spectra of `x`, frames wholly inside the record.

    Parameters
    ----------
    x : array_like
        Signal, uniformly sampled. [any unit]
    fs : float
        Sampling rate. [Hz]
    nperseg : int
        Frame length; bin spacing fs/nperseg. [-]
    hop : int, optional
        Frame step (default nperseg // 4). [-]
    window : str
        A `scipy.signal.get_window` name.

    Returns
    -------
    t : ndarray
        Centre time of each frame. [s]
    f : ndarray
        Frequencies 0 .. fs/2. [Hz]
    amplitude : ndarray
        Amplitude, rows = frequencies, columns = frames, corrected for the
        window's coherent gain. [unit of x]
    """
    x = _check(x, fs, nperseg)
    hop = nperseg // 4 if hop is None else int(hop)
    if not 1 <= hop <= nperseg:
        raise ValueError(f"Parameter 'hop' = {hop!r}; allowed: 1 to nperseg = {nperseg}.")
    w = get_window(window, nperseg, fftbins=True)
    sft = ShortTimeFFT(w, hop, fs, fft_mode="onesided", scale_to="magnitude")
    n = x.size
    p0 = sft.lower_border_end[1]
    p1 = sft.upper_border_begin(n)[1]
    if p1 <= p0:
        p0, p1 = sft.p_min, sft.p_max(n)
    S = np.abs(sft.stft(x, p0=p0, p1=p1))
    S[1:(nperseg + 1) // 2] *= 2  # single-sided: both halves' energy on the positive line
    return sft.t(n, p0, p1), sft.f, S


def speed_from_angle(t, angle):
    """Rotation frequency at every sample from an unwrapped shaft angle. [Hz]

    Parameters
    ----------
    t : array_like
        Sample times. [s]
    angle : array_like
        Unwrapped shaft angle. [rad]
    """
    return np.gradient(np.asarray(angle, dtype=float), np.asarray(t, dtype=float)) / (2 * math.pi)


def speed_from_tach(t, pulses, revs_per_pulse=1.0):
    """Rotation frequency at every sample from tachometer pulse times. [Hz]

    Parameters
    ----------
    t : array_like
        Sample times. [s]
    pulses : array_like
        Times of the pulses, ascending, at least two. [s]
    revs_per_pulse : float
        Revolutions of the shaft between two pulses. [-]

    Notes
    -----
    The speed between two pulses, revs_per_pulse / (t_{k+1} - t_k), is placed at
    their mid-time and interpolated linearly (held constant outside).
    """
    p = np.asarray(pulses, dtype=float)
    if p.size < 2 or np.any(np.diff(p) <= 0):
        raise ValueError("Parameter 'pulses' needs at least two ascending pulse times.")
    mid = 0.5 * (p[1:] + p[:-1])
    return np.interp(np.asarray(t, dtype=float), mid, revs_per_pulse / np.diff(p))


def frame_speeds(speed_hz, fs, t_frames, width=1):
    """Mean of a per-sample speed over each frame: `width` samples centred at `t_frames`. [Hz]

    The mean over the frame, not the value at its centre: a shaft's speed ripples at
    the mesh frequency and jumps at a tooth impact, and the frame's spectrum sees
    the mean.
    """
    s = np.asarray(speed_hz, dtype=float)
    c = np.concatenate([[0.0], np.cumsum(s)])
    mid = np.round(np.asarray(t_frames) * fs).astype(int)
    half = max(int(width), 1) // 2
    lo = np.clip(mid - half, 0, s.size - 1)
    hi = np.clip(mid - half + max(int(width), 1), lo + 1, s.size)
    return (c[hi] - c[lo]) / (hi - lo)


def _speed_bins(frame_speed, values, speed_edges):
    """Largest value of the frames in each speed bin (columns, NaN ignored); NaN where none falls."""
    nb = len(speed_edges) - 1
    b = np.searchsorted(speed_edges, frame_speed, side="right") - 1
    ok = (b >= 0) & (b < nb)
    out = np.full((values.shape[0], nb), np.nan)
    if ok.any():
        order = np.argsort(b[ok], kind="stable")
        bins = b[ok][order]
        v = values[:, ok][:, order]
        starts = np.flatnonzero(np.r_[True, bins[1:] != bins[:-1]])
        out[:, bins[starts]] = np.fmax.reduceat(v, starts, axis=1)  # NaN only where all are
    return out


def order_map(x, fs, speed_hz, max_order, order_step=0.25, speed_edges=None, nperseg=2048,
              hop=None, window="hann", spec=None):
    """Amplitude against shaft order and speed.

    Parameters
    ----------
    x : array_like
        Signal, uniformly sampled. [any unit]
    fs : float
        Sampling rate. [Hz]
    speed_hz : array_like
        Rotation frequency of the reference shaft at every sample. [Hz]
    max_order : float
        Highest order of the map. [-]
    order_step : float
        Spacing of the order grid. [-]
    speed_edges : array_like, optional
        Edges of the speed bins [Hz]; default 100 bins from 0 to the largest speed.
    nperseg, hop, window :
        See `spectrogram`.
    spec : tuple, optional
        A `spectrogram` of the same x, fs, nperseg, hop, window (reused; an even
        nperseg, read back from its frequency axis).

    Returns
    -------
    speed_edges : ndarray
        Edges of the speed bins. [Hz]
    orders : ndarray
        The order grid. [-]
    amplitude : ndarray
        Rows = orders, columns = speed bins: the largest amplitude of the frames
        whose mean speed falls in the bin; NaN where no frame does, or where
        the order is beyond the frame's Nyquist frequency. [unit of x]
    """
    t, f, S = spectrogram(x, fs, nperseg, hop, window) if spec is None else spec
    fsp = frame_speeds(speed_hz, fs, t, 2 * (f.size - 1))
    if speed_edges is None:
        top = float(np.nanmax(fsp))
        if not top > 0:
            raise ValueError("The speed never exceeds 0; an order map needs a turning shaft.")
        speed_edges = np.linspace(0.0, top * (1 + 1e-9), 101)
    speed_edges = np.asarray(speed_edges, dtype=float)
    orders = np.arange(0.0, float(max_order) + 1e-9, float(order_step))
    df = f[1] - f[0]
    # per frame: the amplitude at frequency order * speed, read by linear interpolation of the bins
    F = orders[:, None] * fsp[None, :] / df  # fractional bin of each (order, frame)
    i0 = np.floor(F).astype(int)
    w = F - i0
    inside = (i0 >= 0) & (i0 + 1 < f.size) & (fsp[None, :] > 0)
    i0c = np.clip(i0, 0, f.size - 2)
    cols = np.arange(S.shape[1])[None, :]
    M = (1 - w) * S[i0c, cols] + w * S[i0c + 1, cols]
    M = np.where(inside, M, np.nan)
    return speed_edges, orders, _speed_bins(fsp, M, speed_edges)


def speed_map(x, fs, speed_hz, f_max=None, speed_edges=None, nperseg=2048, hop=None,
              window="hann", spec=None):
    """Amplitude against frequency and speed (the Campbell diagram's background).

    Parameters as `order_map`; `f_max` [Hz] cuts the frequency axis (default fs/2).

    Returns
    -------
    speed_edges : ndarray
        Edges of the speed bins. [Hz]
    f : ndarray
        Frequencies. [Hz]
    amplitude : ndarray
        Rows = frequencies, columns = speed bins (largest amplitude of the
        frames in the bin; NaN where none falls). [unit of x]
    """
    t, f, S = spectrogram(x, fs, nperseg, hop, window) if spec is None else spec
    fsp = frame_speeds(speed_hz, fs, t, 2 * (f.size - 1))
    if speed_edges is None:
        speed_edges = np.linspace(0.0, float(np.nanmax(fsp)) * (1 + 1e-9), 101)
    speed_edges = np.asarray(speed_edges, dtype=float)
    keep = f <= (fs / 2 if f_max is None else float(f_max))
    return speed_edges, f[keep], _speed_bins(fsp, S[keep], speed_edges)


def campbell_crossings(natural_hz, teeth, harmonics, speed_max_hz):
    """Speeds where the mesh harmonics k z f_s pass the natural frequencies.

    Parameters
    ----------
    natural_hz : sequence of float
        Natural frequencies (a rigid-body mode, below 1e-6 of the largest, is skipped). [Hz]
    teeth : int
        Teeth z on the shaft whose speed is the axis (z1 for the pinion). [-]
    harmonics : int
        Mesh harmonics k = 1..harmonics. [-]
    speed_max_hz : float
        Only crossings at or below this speed (the operating speed). [Hz]

    Returns
    -------
    list of dict
        One per crossing, by speed: ``mode`` (index in `natural_hz`), ``harmonic`` k,
        ``speed_hz`` = f_n/(k z) [rev/s], ``speed_rpm``, ``frequency_hz`` = f_n.
    """
    if not (isinstance(harmonics, (int, np.integer)) and 1 <= harmonics <= 1000):
        raise ValueError(f"Parameter 'harmonics' = {harmonics!r}; allowed: an integer 1 to 1000.")
    if not (isinstance(teeth, (int, np.integer)) and teeth >= 1):
        raise ValueError(f"Parameter 'teeth' = {teeth!r}; allowed: an integer >= 1.")
    fn = np.asarray(natural_hz, dtype=float)
    top = float(fn.max()) if fn.size else 0.0
    out = []
    for i, f in enumerate(fn):
        if not f > 1e-6 * top:
            continue
        for k in range(1, harmonics + 1):
            s = f / (k * teeth)
            if s <= speed_max_hz:
                out.append({"mode": i, "harmonic": k, "speed_hz": float(s),
                            "speed_rpm": float(60 * s), "frequency_hz": float(f)})
    return sorted(out, key=lambda c: (c["speed_hz"], c["mode"]))


def campbell_lines(teeth, harmonics, speed_max_hz):
    """End points of the lines f = k z f_s, k = 1..harmonics, from 0 to `speed_max_hz`.

    Returns (k, speed [Hz] pair, frequency [Hz] pair) tuples.
    """
    return [(k, (0.0, float(speed_max_hz)), (0.0, float(k * teeth * speed_max_hz)))
            for k in range(1, int(harmonics) + 1)]
