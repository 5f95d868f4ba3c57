"""A recorder's file: reading it, finding the tachometer's edges, and averaging it.

A measurement is a housing acceleration sampled uniformly in time, usually
with a tachometer channel beside it.  This module reads the formats recorders
and test systems write (`read_table`), picks the channels (`select_channels`),
finds the once-per-revolution edges (`tach_edges`), checks that the record can
be averaged (`load_measurement`), and computes the synchronous average on the
pinion with what a diagnostic expert reads from it (`analyse`): revolutions,
the noise left in the average, the residual and difference signals, the
indicators of `gearcore.diagnostics.indicators` and the energy of the difference signal
per pinion tooth.

Conventions (docs/measurements.md)
----------------------------------
- A tachometer pulse's rising edge marks the moment pinion tooth 0 begins its
  mesh period: docs/model.md 3's tooth index, phi2 = 2*pi*k.  ``tach_offset_teeth=X``
  says that the edge marks tooth X instead (X may be fractional); the average
  is then turned by X teeth so its angle is phi2 again.
- With ``pulses_per_rev`` N > 1 the first edge of the record counts as the
  revolution mark.
- Without a tachometer (``rpm=``), the speed is taken as constant and the
  record's first sample as angle 0: the tooth numbering is then arbitrary.

Every problem with a file raises `MeasurementError` (a ValueError) with one
line that says what is wrong and what is allowed.
"""

from __future__ import annotations

import csv
import math
import os
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.io import wavfile

from ..model.geometry import mesh_frequency
from ..model.params import GearboxParams
from ..model.result import Result, SIGNALS
from ..model.simulate import simulate
from .indicators import condition_indicators
from .signals import housing_response, measure, shaft_angle, tachometer
from .tsa import cubic_spline, difference_signal, residual_signal, synchronous_average

__all__ = [
    "MeasurementError", "FORMATS", "MAX_FILE_BYTES", "Table", "read_table", "parse_channels",
    "select_channels", "tach_edges", "Record", "load_measurement", "check_record",
    "MeasuredAverage", "analyse", "tooth_energy", "write_table", "speed_drift", "synthetic_record",
    "analyse_bytes", "analyse_upload", "decimate_minmax",
]

#: Largest file read. [bytes]
MAX_FILE_BYTES = 512 * 1024 * 1024
#: File suffixes read, and what each is.
FORMATS = {
    ".wav": "WAV (int16, int32 or float32 PCM, any number of channels)",
    ".csv": "CSV with a header line (a time column 't' or 'time' [s], or --fs)",
    ".npz": "NPZ (one array per channel, and 'fs' [Hz] or 't' [s])",
    ".parquet": "Parquet (one column per channel, and a time column or --fs)",
    ".uff": "UFF 58 (universal file format, one data set per channel)",
    ".unv": "UFF 58 (universal file format, one data set per channel)",
}
_TIME_NAMES = ("t", "time", "time_s", "t_s", "time [s]")


class MeasurementError(ValueError):
    """A file that cannot be read or averaged (one line: what, and what is allowed)."""


@dataclass
class Table:
    """The channels of a file, sampled uniformly.

    Attributes
    ----------
    fs : float
        Sampling rate. [Hz]
    names : list of str
        Channel names in file order.
    data : list of ndarray
        One float array per channel, same length.
    source : str
        The file read and its format.
    """

    fs: float
    names: list
    data: list
    source: str = ""

    def __len__(self):
        return len(self.data[0]) if self.data else 0


def _fs_from_time(t, where):
    t = np.asarray(t, dtype=float)
    if t.size < 2 or not np.all(np.isfinite(t)):
        raise MeasurementError(f"{where}: the time column must hold at least 2 finite values.")
    dt = np.diff(t)
    mean = (t[-1] - t[0]) / (t.size - 1)
    if not mean > 0 or np.max(np.abs(dt - mean)) > 1e-3 * mean:
        raise MeasurementError(f"{where}: the time column is not uniform and increasing; allowed: "
                               "samples at equal steps.")
    return 1.0 / mean


def _split_time(names, cols, fs, where):
    """(fs, names, cols) with the time column taken out (or fs given)."""
    low = [str(n).strip().lower() for n in names]
    k = next((i for i, n in enumerate(low) if n in _TIME_NAMES), None)
    if k is not None:
        fs_t = _fs_from_time(cols[k], where)
        names = names[:k] + names[k + 1:]
        cols = cols[:k] + cols[k + 1:]
        fs = fs_t if fs is None else fs
    if fs is None:
        raise MeasurementError(f"{where}: no time column ({', '.join(_TIME_NAMES[:2])}) and no "
                               "sampling rate; give --fs HZ.")
    return fs, names, cols


def _read_wav(path, fs):
    try:
        rate, x = wavfile.read(path, mmap=False)
    except (ValueError, EOFError, OSError) as exc:
        raise MeasurementError(f"{path}: not a readable WAV file ({str(exc).splitlines()[0]}).") from None
    if x.dtype.kind not in "iuf":
        raise MeasurementError(f"{path}: WAV sample type {x.dtype} is not supported; allowed: "
                               "int16, int32, float32, float64.")
    x = x.reshape(len(x), -1)
    names = [str(i) for i in range(x.shape[1])]
    data = [x[:, i].astype(float) for i in range(x.shape[1])]
    return Table(float(rate if fs is None else fs), names, data, f"{path} (WAV {x.dtype})")


def _read_csv(path, fs):
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            head = fh.readline()
            names = next(csv.reader([head]))
            rows = fh.read()
    except UnicodeDecodeError:
        raise MeasurementError(f"{path}: not a table (not UTF-8 text).") from None
    names = [n.strip() for n in names]
    if not names or all(_is_number(n) for n in names):
        raise MeasurementError(f"{path}: a CSV file needs a header line naming its columns.")
    try:
        arr = np.loadtxt(rows.splitlines(), delimiter=",", ndmin=2)
    except ValueError as exc:
        raise MeasurementError(f"{path}: not a numeric table after the header "
                               f"({str(exc).splitlines()[0]}).") from None
    if arr.shape[1] != len(names):
        raise MeasurementError(f"{path}: {arr.shape[1]} columns of numbers under {len(names)} names.")
    cols = [arr[:, i] for i in range(arr.shape[1])]
    fs, names, cols = _split_time(names, cols, fs, path)
    return Table(fs, names, cols, f"{path} (CSV)")


def _is_number(s):
    try:
        float(s)
        return True
    except ValueError:
        return False


def _read_npz(path, fs):
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: np.asarray(z[k]) for k in z.files}
    except (ValueError, OSError, zipfile.BadZipFile) as exc:
        raise MeasurementError(f"{path}: not a readable NPZ file ({str(exc).splitlines()[0]}).") from None
    if "fs" in arrays:
        fs = float(arrays.pop("fs")) if fs is None else fs
    names = [k for k in arrays if arrays[k].ndim == 1 and arrays[k].dtype.kind in "iuf"]
    cols = [arrays[k].astype(float) for k in names]
    if not cols:
        raise MeasurementError(f"{path}: no one-dimensional numeric array in the NPZ file.")
    fs, names, cols = _split_time(names, cols, fs, path)
    return Table(fs, names, cols, f"{path} (NPZ)")


def _read_parquet(path, fs):
    try:
        import pyarrow.parquet as pq
        import pyarrow as pa
    except ImportError:
        raise MeasurementError("reading Parquet needs pyarrow: pip install 'gearcore-lab[sweep]'.") from None
    try:
        table = pq.read_table(path)
    except (pa.ArrowException, OSError) as exc:
        raise MeasurementError(f"{path}: not a readable Parquet file ({str(exc).splitlines()[0]}).") from None
    names, cols = [], []
    for name in table.column_names:
        col = table.column(name)
        if pa.types.is_integer(col.type) or pa.types.is_floating(col.type):
            names.append(name)
            cols.append(np.asarray(col.to_numpy(zero_copy_only=False), dtype=float))
    if not cols:
        raise MeasurementError(f"{path}: no numeric column in the Parquet file.")
    fs, names, cols = _split_time(names, cols, fs, path)
    return Table(fs, names, cols, f"{path} (Parquet)")


def _read_uff(path, fs):
    try:
        import pyuff
    except ImportError:
        raise MeasurementError("reading UFF needs pyuff: pip install 'gearcore-lab[measure]'.") from None
    try:
        uff = pyuff.UFF(str(path))
        types = list(uff.get_set_types())
        idx = [i for i, t in enumerate(types) if int(t) == 58]
        sets = [uff.read_sets(i) for i in idx]
    except Exception as exc:  # noqa: BLE001 - pyuff raises bare Exceptions on bad files
        raise MeasurementError(f"{path}: not a readable UFF file ({str(exc).splitlines()[0]}).") from None
    if not sets:
        raise MeasurementError(f"{path}: no UFF data set 58 (function at nodes) in the file.")
    names, cols, rate = [], [], None
    for i, s in enumerate(sets):
        y = np.asarray(s["data"])
        if np.iscomplexobj(y):
            raise MeasurementError(f"{path}: UFF data set {i} is complex; allowed: a real time record.")
        x = np.asarray(s.get("x", []), dtype=float)
        r = _fs_from_time(x, f"{path} (UFF set {i})") if x.size > 1 else None
        if rate is None:
            rate = r
        elif r is not None and abs(r - rate) > 1e-6 * rate:
            raise MeasurementError(f"{path}: UFF sets sampled at {rate:g} and {r:g} Hz; allowed: one rate.")
        label = str(s.get("id1", "")).strip() or str(i)
        names.append(label)
        cols.append(y.astype(float))
    n = min(len(c) for c in cols)
    if any(len(c) != n for c in cols):
        raise MeasurementError(f"{path}: the UFF sets have different lengths; allowed: one length.")
    fs = rate if fs is None else fs
    if fs is None:
        raise MeasurementError(f"{path}: the UFF sets carry no time step; give --fs HZ.")
    return Table(float(fs), names, cols, f"{path} (UFF 58)")


_READERS = {".wav": _read_wav, ".csv": _read_csv, ".npz": _read_npz, ".parquet": _read_parquet,
            ".uff": _read_uff, ".unv": _read_uff}


def read_table(path, fs=None, max_bytes=None):
    """Read every channel of a recorder's file.

    Parameters
    ----------
    path : str or Path
        A file whose suffix is one of `FORMATS`.
    fs : float, optional
        Sampling rate, when the file has none (or to override it). [Hz]
    max_bytes : int, optional
        Largest file accepted; default `MAX_FILE_BYTES`. [bytes]

    Returns
    -------
    Table

    Raises
    ------
    MeasurementError
        Unknown format, unreadable file, over the size limit, too short,
        NaN or infinite values.
    """
    path = Path(path)
    max_bytes = MAX_FILE_BYTES if max_bytes is None else max_bytes
    if not path.is_file():
        raise MeasurementError(f"{path}: no such file.")
    size = os.path.getsize(path)
    if size > max_bytes:
        raise MeasurementError(f"{path}: {size / 2**20:.1f} MiB is over the size limit of "
                               f"{max_bytes / 2**20:.0f} MiB.")
    suffix = path.suffix.lower()
    if suffix not in _READERS:
        raise MeasurementError(f"{path}: unknown format {suffix or '(no suffix)'!r}; allowed: "
                               + ", ".join(sorted(FORMATS)) + ".")
    if fs is not None and not (math.isfinite(fs) and fs > 0):
        raise MeasurementError(f"--fs = {fs!r}; allowed: a positive sampling rate in Hz.")
    try:
        table = _READERS[suffix](str(path), fs)
    except OSError as exc:
        raise MeasurementError(f"{path}: cannot be read ({exc.strerror or exc}).") from None
    except MemoryError:
        raise MeasurementError(f"{path}: too large to read into memory.") from None
    if not (math.isfinite(table.fs) and table.fs > 0):
        raise MeasurementError(f"{path}: sampling rate {table.fs!r}; allowed: a positive rate in Hz.")
    if len(table) < 16:
        raise MeasurementError(f"{path}: {len(table)} samples; allowed: at least 16.")
    for name, col in zip(table.names, table.data):
        bad = ~np.isfinite(col)
        if bad.any():
            raise MeasurementError(f"{path}: channel {name!r} holds {int(bad.sum())} NaN or infinite "
                                   f"value(s), the first at sample {int(np.argmax(bad))}; allowed: "
                                   "finite numbers only.")
    return table


def parse_channels(text):
    """``"accel=0,tach=1"`` -> {"accel": "0", "tach": "1"} (values: index or name)."""
    out = {}
    for item in (text or "").split(","):
        item = item.strip()
        if not item:
            continue
        if "=" not in item:
            raise MeasurementError(f"--channels expects ROLE=INDEX_OR_NAME items such as "
                                   f"'accel=0,tach=1', not {item!r}.")
        role, ch = (s.strip() for s in item.split("=", 1))
        if role not in ("accel", "tach"):
            raise MeasurementError(f"--channels role {role!r} is not known; allowed: accel, tach.")
        out[role] = ch
    return out


def select_channels(table, channels=None):
    """(accel, tach or None) of a `Table` by ``{"accel": index_or_name, "tach": ...}``.

    Default: accel is the first channel, tach the second if there is one.
    """
    channels = dict(channels or {})
    if "accel" not in channels:
        channels["accel"] = "0"
    if "tach" not in channels and len(table.names) > 1 and channels["accel"] in ("0", table.names[0]):
        channels["tach"] = "1"

    def pick(role):
        key = str(channels[role])
        if key in table.names:
            return table.data[table.names.index(key)]
        if key.lstrip("-").isdigit():
            i = int(key)
            if 0 <= i < len(table.names):
                return table.data[i]
        raise MeasurementError(f"--channels {role}={key!r}: no such channel; allowed: an index 0.."
                               f"{len(table.names) - 1} or a name: {', '.join(table.names)}.")

    return pick("accel"), (pick("tach") if "tach" in channels else None)


def tach_edges(t, v, threshold=None, hysteresis=0.1, holdoff=None):
    """Times of the tachometer's rising edges, with hysteresis and debouncing. [s]

    Parameters
    ----------
    t : ndarray
        Sample times. [s]
    v : ndarray
        Tachometer signal (any unit).
    threshold : float, optional
        Level of the rising edge; default halfway between the 1st and 99th
        percentile. [unit of v]
    hysteresis : float
        Fraction of that percentile range by which the signal must fall below
        the threshold before the next edge counts (rejects noise on the edge). [-]
    holdoff : float, optional
        Edges closer than this to the previous one are contact bounce and
        dropped; default half the 90th percentile of the spacings of the
        edges found (bounces make the short ones). [s]

    Returns
    -------
    ndarray
        Edge times, linearly interpolated at the threshold. [s]
    """
    t = np.asarray(t, dtype=float)
    v = np.asarray(v, dtype=float)
    lo, hi = np.percentile(v, [1, 99])
    span = hi - lo
    if threshold is None:
        threshold = 0.5 * (lo + hi)
    low_level = threshold - hysteresis * span
    above = v >= threshold
    below = v < low_level
    # a Schmitt trigger: armed after the signal was below low_level, fires on reaching threshold
    idx = []
    armed = bool(below[0]) or not above[0]
    cand = np.flatnonzero(above[1:] & ~above[:-1]) + 1  # rising crossings of the threshold
    last_low = np.maximum.accumulate(np.where(below, np.arange(v.size), -1))
    prev = -1
    for k in cand:
        if last_low[k] > prev or (prev < 0 and armed):
            idx.append(k)
            prev = k
    idx = np.asarray(idx, dtype=int)
    if idx.size == 0:
        return np.empty(0)
    frac = (threshold - v[idx - 1]) / np.where(v[idx] != v[idx - 1], v[idx] - v[idx - 1], 1.0)
    times = t[idx - 1] + np.clip(frac, 0, 1) * (t[idx] - t[idx - 1])
    if times.size > 2:
        # bounces make short intervals; the true spacing is among the longest ones
        hold = 0.5 * float(np.percentile(np.diff(times), 90)) if holdoff is None else float(holdoff)
        keep = [0]
        for i in range(1, times.size):
            if times[i] - times[keep[-1]] >= hold:
                keep.append(i)
        times = times[keep]
    return times


@dataclass
class Record:
    """A measurement ready to average.

    Attributes
    ----------
    t : ndarray
        Sample times from the file's first sample. [s]
    fs : float
        Sampling rate. [Hz]
    accel : ndarray
        Housing acceleration. [m/s^2]
    tach : ndarray or None
        Tachometer channel as recorded.
    pulses : ndarray
        Revolution marks of the pinion (edges, or constant-speed marks from rpm). [s]
    pulses_per_rev : int
        Tachometer edges per pinion revolution. [-]
    speed_source : str
        "tach" or "rpm".
    source : str
        The file and its format.
    """

    t: np.ndarray
    fs: float
    accel: np.ndarray
    tach: np.ndarray | None
    pulses: np.ndarray
    pulses_per_rev: int
    speed_source: str
    source: str = ""
    edges: np.ndarray = field(default_factory=lambda: np.empty(0))

    @property
    def revolutions(self):
        """Complete pinion revolutions between the first and last mark. [-]"""
        return max(int(math.floor((self.pulses.size - 1) / self.pulses_per_rev + 1e-9)), 0)

    @property
    def speed_rpm(self):
        """Mean pinion speed over the marked revolutions. [rpm]"""
        if self.pulses.size < 2:
            return math.nan
        revs = (self.pulses.size - 1) / self.pulses_per_rev
        return 60.0 * revs / (self.pulses[-1] - self.pulses[0])

    @property
    def speed_drift(self):
        """Largest minus smallest revolution speed over the mean. [-]"""
        if self.pulses.size < 3:
            return 0.0
        per = self.pulses[::self.pulses_per_rev]
        if per.size < 3:
            return 0.0
        s = 1.0 / np.diff(per)
        return float(np.ptp(s) / s.mean())


def load_measurement(path, channels=None, scale=1.0, rpm=None, pulses_per_rev=1, fs=None,
                     tach_threshold=None, tach_holdoff=None, max_bytes=None):
    """Read a file and find its revolutions.

    Parameters
    ----------
    path : str or Path
    channels : dict or str, optional
        ``{"accel": ..., "tach": ...}`` or ``"accel=0,tach=1"`` (index or name).
    scale : float
        Factor from the file's unit to m/s^2. [m/s^2 per unit]
    rpm : float, optional
        Pinion speed when there is no tachometer channel. [rpm]
    pulses_per_rev : int
        Tachometer edges per pinion revolution. [-]
    fs : float, optional
        Sampling rate for files without one. [Hz]
    tach_threshold, tach_holdoff : float, optional
        See `tach_edges`.

    Returns
    -------
    Record
    """
    if isinstance(channels, str):
        channels = parse_channels(channels)
    if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale != 0):
        raise MeasurementError(f"--scale = {scale!r}; allowed: a finite, non-zero factor to m/s^2.")
    if not (isinstance(pulses_per_rev, (int, np.integer)) and 1 <= pulses_per_rev <= 10000):
        raise MeasurementError(f"--pulses-per-rev = {pulses_per_rev!r}; allowed: an integer 1..10000.")
    if rpm is not None and not (math.isfinite(rpm) and rpm > 0):
        raise MeasurementError(f"--rpm = {rpm!r}; allowed: a positive speed in rpm.")
    table = read_table(path, fs=fs, max_bytes=max_bytes)
    if rpm is not None and channels is not None and "tach" in channels:
        raise MeasurementError("give either a tach channel or --rpm, not both.")
    if rpm is not None:
        channels = {**(channels or {}), "tach": None}
    accel, tach = select_channels(table, {k: v for k, v in (channels or {}).items() if v is not None})
    if rpm is not None:
        tach = None
    n = accel.size
    t = np.arange(n) / table.fs
    accel = accel * float(scale)
    if tach is None:
        if rpm is None:
            raise MeasurementError(f"{path}: one channel and no --rpm; give a tach channel "
                                   "(--channels accel=0,tach=1) or the pinion speed (--rpm N).")
        period = 60.0 / rpm
        pulses = np.arange(0.0, t[-1] + 1e-12, period)
        edges = pulses
        ppr, source = 1, "rpm"
    else:
        edges = tach_edges(t, tach, threshold=tach_threshold, holdoff=tach_holdoff)
        if edges.size < 2:
            raise MeasurementError(f"{path}: no tach edges found in the tach channel ({edges.size} "
                                   "rising edge(s)); check --channels, or give --rpm.")
        pulses, ppr, source = edges, int(pulses_per_rev), "tach"
    return Record(t=t, fs=table.fs, accel=accel, tach=tach, pulses=pulses, pulses_per_rev=ppr,
                  speed_source=source, source=table.source, edges=edges)


#: Fewest revolutions averaged.
MIN_REVOLUTIONS = 3
#: Smallest sampling rate over the mesh frequency.
MIN_FS_OVER_MESH = 4.0


def check_record(record, z1):
    """Raise `MeasurementError` if the record cannot be averaged on a z1-tooth pinion."""
    n = record.revolutions
    if n < MIN_REVOLUTIONS:
        raise MeasurementError(f"{record.source}: {n} complete revolution(s) found; allowed: at least "
                               f"{MIN_REVOLUTIONS}. Record a longer run.")
    f_mesh = mesh_frequency(2 * math.pi * record.speed_rpm / 60.0, z1)
    if record.fs < MIN_FS_OVER_MESH * f_mesh:
        raise MeasurementError(f"{record.source}: sample rate {record.fs:g} Hz is under 4 times the "
                               f"mesh frequency ({f_mesh:.1f} Hz at {record.speed_rpm:.1f} rpm, "
                               f"z1 = {z1}); allowed: fs >= {MIN_FS_OVER_MESH * f_mesh:.0f} Hz.")


@dataclass
class MeasuredAverage:
    """The synchronous average of a record on the pinion, and what it shows.

    Attributes
    ----------
    angle : ndarray
        Pinion angle phi2 of each average sample (docs/model.md 3's tooth numbering). [rad]
    x : ndarray
        The average. [m/s^2]
    per_revolution : ndarray (N, M)
        Each revolution resampled (turned like `x`). [m/s^2]
    revolutions : int
    z1 : int
    shaft_hz : float
        Mean pinion rotation frequency. [Hz]
    spectrum : ndarray (complex)
        rfft(x)/M: the complex amplitude of each order. [m/s^2]
    noise_var : ndarray
        Variance of each order's complex amplitude in the average, from the
        revolution-to-revolution spread, smoothed over orders. [(m/s^2)^2]
    noise_rms : float
        Rms of the noise left in the average. [m/s^2]
    residual, difference : ndarray
        See `gearcore.diagnostics.tsa`. [m/s^2]
    indicators : dict
        `gearcore.diagnostics.indicators.condition_indicators` of the average.
    tooth_energy : ndarray (z1,)
        Energy of the difference signal over each pinion tooth's mesh period,
        as a share of the whole. [-]
    tach_offset_teeth : float
    """

    angle: np.ndarray
    x: np.ndarray
    per_revolution: np.ndarray
    revolutions: int
    z1: int
    shaft_hz: float
    spectrum: np.ndarray
    noise_var: np.ndarray
    noise_rms: float
    residual: np.ndarray
    difference: np.ndarray
    indicators: dict
    tooth_energy: np.ndarray
    tach_offset_teeth: float = 0.0
    dof: int = 0

    @property
    def speed_rpm(self):
        return 60.0 * self.shaft_hz


def _turn(x, teeth, z1):
    """x (rows: revolutions of M samples) turned so that angle phi2 = theta + 2*pi*teeth/z1."""
    if teeth == 0:
        return x
    M = x.shape[-1]
    n = np.arange(M // 2 + 1)
    X = np.fft.rfft(x, axis=-1) * np.exp(-2j * math.pi * n * teeth / z1)
    return np.fft.irfft(X, n=M, axis=-1)


def tooth_energy(difference, z1):
    """Share of the difference signal's energy in each pinion tooth's mesh period. [-]

    Tooth k's period is phi2 in [2*pi*k/z1, 2*pi*(k+1)/z1) (docs/model.md 3).
    """
    d = np.asarray(difference, dtype=float)
    M = d.size
    edges = np.round(np.arange(z1 + 1) * M / z1).astype(int)
    e = np.array([np.sum(d[edges[k]:edges[k + 1]] ** 2) for k in range(z1)])
    s = e.sum()
    return e / s if s > 0 else e


def smooth_noise(per_rev_spectra, width):
    """Variance of the mean's complex amplitude per order, smoothed over `width` orders."""
    P = per_rev_spectra
    N = P.shape[0]
    var = np.sum(np.abs(P - P.mean(axis=0)) ** 2, axis=0) / (N - 1) / N
    w = max(int(width) | 1, 1)
    kernel = np.ones(w) / w
    padded = np.pad(var, w // 2, mode="reflect")
    return np.convolve(padded, kernel, mode="valid")


def analyse(record, z1, tach_offset_teeth=0.0, samples_per_rev=None):
    """Synchronous average of a `Record` on the pinion, its noise and indicators.

    Parameters
    ----------
    record : Record
    z1 : int
        Pinion teeth. [-]
    tach_offset_teeth : float
        The tooth whose mesh period the tachometer edge starts (see the module notes). [-]
    samples_per_rev : int, optional
        Angle samples per revolution; default the time samples per revolution,
        rounded up to an even number.

    Returns
    -------
    MeasuredAverage
    """

    check_record(record, z1)
    if not math.isfinite(tach_offset_teeth):
        raise MeasurementError(f"--tach-offset-teeth = {tach_offset_teeth!r}; allowed: a finite "
                               f"number of teeth.")
    if samples_per_rev is None:
        spr = record.fs * 60.0 / record.speed_rpm
        samples_per_rev = int(math.ceil(spr / 2) * 2)
    _, _, per_rev = synchronous_average(record.t, record.accel, record.pulses,
                                        samples_per_rev=samples_per_rev,
                                        revs_per_pulse=1.0 / record.pulses_per_rev)
    per_rev = _turn(per_rev, float(tach_offset_teeth), z1)
    N, M = per_rev.shape
    x = per_rev.mean(axis=0)
    P = np.fft.rfft(per_rev, axis=1) / M
    noise_var = smooth_noise(P, z1)
    # rms of the noise in the average: Parseval over the one-sided spectrum
    nv = noise_var.copy()
    nv[1:-1] *= 2
    diff = difference_signal(x, z1)
    return MeasuredAverage(
        angle=2 * math.pi * np.arange(M) / M, x=x, per_revolution=per_rev, revolutions=N, z1=int(z1),
        shaft_hz=record.speed_rpm / 60.0, spectrum=P.mean(axis=0), noise_var=noise_var,
        noise_rms=float(np.sqrt(nv.sum())), residual=residual_signal(x, z1), difference=diff,
        indicators=condition_indicators(x, z1), tooth_energy=tooth_energy(diff, z1),
        tach_offset_teeth=float(tach_offset_teeth), dof=int(2 * (N - 1) * max(int(z1) | 1, 1)))


# ---------------------------------------------------------------------------
# Writing records (for tests, the benchmark and examples)
# ---------------------------------------------------------------------------

def write_table(path, fs, channels, wav_dtype="float32"):
    """Write channels {name: array} sampled at fs to WAV, CSV, NPZ, Parquet or UFF 58.

    WAV stores the channels in dict order (names are lost) as `wav_dtype`
    ("int16", "int32" scale each file to its full range, so keep track of the
    factor: it is returned); the others keep names and write a time column
    (CSV, Parquet), ``fs`` (NPZ) or the abscissa step (UFF).

    Returns
    -------
    float
        Factor from the written numbers back to the input's unit (1 except for
        integer WAV).
    """
    path = Path(path)
    names = list(channels)
    cols = [np.asarray(channels[k], dtype=float) for k in names]
    n = cols[0].size
    suffix = path.suffix.lower()
    factor = 1.0
    if suffix == ".wav":
        x = np.stack(cols, axis=1)
        if wav_dtype in ("int16", "int32"):
            info = np.iinfo(wav_dtype)
            factor = float(np.max(np.abs(x))) / (info.max - 1) or 1.0
            x = np.round(x / factor).astype(wav_dtype)
        else:
            x = x.astype(wav_dtype)
        wavfile.write(path, int(round(fs)), x)
    elif suffix == ".csv":
        t = np.arange(n) / fs
        np.savetxt(path, np.column_stack([t, *cols]), delimiter=",", header=",".join(["t", *names]),
                   comments="", fmt="%.9g")
    elif suffix == ".npz":
        np.savez(path, fs=np.float64(fs), **dict(zip(names, cols)))
    elif suffix == ".parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        pq.write_table(pa.table({"t": np.arange(n) / fs, **dict(zip(names, cols))}), path)
    elif suffix in (".uff", ".unv"):
        import pyuff

        t = np.arange(n) / fs
        sets = []
        for i, (name, col) in enumerate(zip(names, cols)):
            sets.append(dict(
                type=58, binary=0, id1=name, id2="gearcore", id3="", id4="", id5="",
                func_type=1, func_id=i + 1, ver_num=0, load_case_id=0, rsp_ent_name="gearbox",
                rsp_node=i + 1, rsp_dir=3, ref_ent_name="NONE", ref_node=0, ref_dir=0,
                ord_data_type=4, num_pts=n, abscissa_spacing=1, abscissa_min=0.0,
                abscissa_inc=1.0 / fs, z_axis_value=0.0,
                abscissa_spec_data_type=17, abscissa_len_unit_exp=0, abscissa_force_unit_exp=0,
                abscissa_temp_unit_exp=0, abscissa_axis_lab="Time", abscissa_axis_units_lab="s",
                ordinate_spec_data_type=12 if name != "tach" else 0, ordinate_len_unit_exp=1,
                ordinate_force_unit_exp=0, ordinate_temp_unit_exp=0, ordinate_axis_lab=name,
                ordinate_axis_units_lab="m/s^2" if name != "tach" else "V",
                orddenom_spec_data_type=0, orddenom_len_unit_exp=0, orddenom_force_unit_exp=0,
                orddenom_temp_unit_exp=0, orddenom_axis_lab="NONE", orddenom_axis_units_lab="NONE",
                z_axis_spec_data_type=0, z_axis_len_unit_exp=0, z_axis_force_unit_exp=0,
                z_axis_temp_unit_exp=0, z_axis_axis_lab="NONE", z_axis_axis_units_lab="NONE",
                data=col, x=t))
        pyuff.UFF(str(path)).write_sets(sets, mode="overwrite")
    else:
        raise MeasurementError(f"{path}: unknown format {suffix!r}; allowed: "
                               + ", ".join(sorted(FORMATS)) + ".")
    return factor


def speed_drift(result, drift=0.01, fs=None):
    """A steady `Result` replayed with its speed drifting, on a new uniform time grid.

    The pinion's angle phi2(t) of the run is kept as the source; the new run
    turns with speed w*(1 + drift*(t/t_len - 1/2)) (a ramp: the speed changes by
    `drift` of its mean over the record), and every output is taken at the
    angle reached (Da and the forces by cubic interpolation, as a function of
    angle).  The excitation is thus that of the steady run at each angle; the
    small change of the dynamics with speed is left out.

    Parameters
    ----------
    result : gearcore.Result
        A steady run.
    drift : float
        Total relative change of speed over the record. [-]
    fs : float, optional
        New sampling rate; default the run's. [Hz]

    Returns
    -------
    gearcore.Result
    """

    t = np.asarray(result.t, dtype=float)
    phi = shaft_angle(result, "pinion")
    fs = 1.0 / np.mean(np.diff(t)) if fs is None else float(fs)
    w = (phi[-1] - phi[0]) / (t[-1] - t[0])
    length = t[-1] - t[0]
    # phi'(s) = phi0 + w*(s + drift*(s^2/(2L) - s/2)), s = time from the start; stop inside the run
    s = np.arange(0.0, length * 1.2, 1.0 / fs)
    new_phi = phi[0] + w * (s + drift * (s * s / (2 * length) - s / 2))
    s = s[new_phi <= phi[-1] - 1e-9]
    new_phi = new_phi[:s.size]
    src_t = np.interp(new_phi, phi, t)  # source time at each new angle
    z1 = result.param_value("z1")
    speed = 1 + drift * (s / length - 0.5)
    out = {"t": t[0] + s}
    for name in SIGNALS:
        if name in ("t", "tau", "tooth", "period"):
            continue
        y = np.asarray(result[name], dtype=float)
        out[name] = cubic_spline(t, y, src_t) if name in ("Da", "F", "Kd", "F_t") else np.interp(src_t, t, y)
    for name in ("w1", "w2", "w3", "w4", "Dv"):
        out[name] = out[name] * speed
    pos = np.mod(new_phi * z1 / (2 * math.pi), z1)
    out["tooth"] = np.floor(pos).astype(np.int16) % z1
    out["tau"] = pos - np.floor(pos)
    out["period"] = np.full(s.size, 4, dtype=np.int8)
    meta = dict(result.meta)
    return Result(out, meta, result.params_dict())


def synthetic_record(params, revolutions=25, *, fs=25600.0, path=((2300.0, 0.06), (5700.0, 0.04)),
                     snr_db=15.0, drift=0.01, seed=0, random_level=0.2, tones=None,
                     tach_offset_teeth=0.0, result=None, max_seconds=60.0):
    """A measured-like record of a gearbox: accel and tach channels at `fs`.

    The steady run of `params` (`gearcore.simulate`) is replayed with its speed
    drifting (`speed_drift`), resampled at `fs`, passed through the housing
    modes of `path` in series (`gearcore.diagnostics.signals.housing_response`), and made
    measured-like by `gearcore.diagnostics.signals.measure` (other shaft's tones, random
    vibration, white sensor noise at `snr_db`, a tachometer on the pinion).

    Parameters
    ----------
    params : GearboxParams or dict
    revolutions : int
        Complete pinion revolutions between the record's first and last tach
        edge (the record starts and ends half a revolution from an edge). [-]
    fs : float
        Sampling rate of the record. [Hz]
    path : sequence of (f_h [Hz], zeta [-])
        Housing modes between the mesh and the sensor.
    snr_db : float
        Synchronous part over sensor noise. [dB]
    drift : float
        Total relative speed change over the record. [-]
    seed : int
        Seed of the random parts.
    tach_offset_teeth : float
        The tach edge marks this tooth entering mesh (0: the convention of docs/model.md 3). [-]
    result : gearcore.Result, optional
        A steady run of `params` to reuse (at least `revolutions` + 2 long);
        the record is cut from its start.

    Returns
    -------
    dict
        "fs" [Hz], "accel" [m/s^2], "tach" [V], "result" (the drifted run).
    """

    p = params if isinstance(params, GearboxParams) else GearboxParams.from_dict(dict(params))
    z1 = p.z1
    if not (isinstance(revolutions, (int, np.integer)) and revolutions >= 1):
        raise ValueError(f"Parameter 'revolutions' = {revolutions!r}; allowed: an integer >= 1.")
    if result is None:
        result = simulate(p.copy(show_mesh=(int(revolutions) + 3) * z1,
                                 settle_mesh=max(p.settle_mesh, 2 * z1)), "steady",
                          max_seconds=max_seconds)
    # revolutions + 1 turns from half a turn past a mark: `revolutions` complete ones between
    # the first and the last tach edge
    phi = shaft_angle(result, "pinion")
    a0 = 2 * math.pi * (math.floor(phi[0] / (2 * math.pi)) + 0.5)
    a0 = a0 if a0 >= phi[0] else a0 + 2 * math.pi
    a1 = a0 + 2 * math.pi * (revolutions + 1)
    if a1 > phi[-1]:
        raise ValueError(f"The run holds {(phi[-1] - phi[0]) / (2 * math.pi):.1f} revolutions; "
                         f"allowed: at least {revolutions + 2} for {revolutions} in the record.")
    i0, i1 = np.searchsorted(phi, [a0, a1])
    result = result.select(t_min=result.t[i0], t_max=result.t[i1 - 1])
    run = speed_drift(result, drift, fs)
    sig = run.signals
    da = sig["Da"]
    for f_h, zeta in path:
        da = housing_response(da, fs, f_h, zeta, 1.0)
    sig["Da"] = da
    run = Result(sig, run.meta, run.params_dict())
    kw = {} if tones is None else {"tones": tones}
    m = measure(run, housing=None, snr_db=snr_db, seed=seed, random_level=random_level, **kw)
    tach = m.tach
    if tach_offset_teeth:
        # the edge where tooth X enters mesh: phi2 = 2*pi*(k + X/z1)
        tach = tachometer(m.t, shaft_angle(run, "pinion") - 2 * math.pi * tach_offset_teeth / z1)
    return {"fs": fs, "accel": m.x, "tach": tach, "result": run}


def decimate_minmax(t, x, points=4000):
    """(t, x) reduced to at most `points` samples keeping each bucket's min and max (for plots)."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if x.size <= points:
        return t, x
    b = max(1, x.size // (points // 2))
    n = (x.size // b) * b
    xs = x[:n].reshape(-1, b)
    ts = t[:n].reshape(-1, b)
    i_min, i_max = xs.argmin(axis=1), xs.argmax(axis=1)
    rows = np.arange(xs.shape[0])
    first = np.minimum(i_min, i_max)
    second = np.maximum(i_min, i_max)
    tt = np.stack([ts[rows, first], ts[rows, second]], axis=1).ravel()
    xx = np.stack([xs[rows, first], xs[rows, second]], axis=1).ravel()
    return tt, xx


def analyse_bytes(name, data, z1, *, channels=None, scale=1.0, rpm=None, pulses_per_rev=1,
                  tach_offset_teeth=0.0, fs=None, max_bytes=None, points=4000, max_edges=400):
    """Read an uploaded file's bytes and average it: a worker's job (plain arguments).

    Returns
    -------
    dict
        "average" (`MeasuredAverage`, without its `per_revolution` rows), "raw_t", "raw_x" (decimated accel, [s], [m/s^2]),
        "edges" (the first `max_edges` revolution marks [s]), "n_edges", "fs", "source",
        "speed_rpm", "speed_drift", "speed_source", "duration_s".
    """

    suffix = Path(str(name)).suffix.lower()
    if suffix not in _READERS:
        raise MeasurementError(f"{name}: unknown format {suffix or '(no suffix)'!r}; allowed: "
                               + ", ".join(sorted(FORMATS)) + ".")
    with tempfile.TemporaryDirectory(prefix="gearcore-upload-") as tmp:
        path = Path(tmp) / f"upload{suffix}"
        path.write_bytes(data)
        try:
            rec = load_measurement(path, channels=channels, scale=scale, rpm=rpm,
                                   pulses_per_rev=pulses_per_rev, fs=fs, max_bytes=max_bytes)
        except MeasurementError as exc:
            raise MeasurementError(str(exc).replace(str(path), str(name))) from None
    rec.source = rec.source.replace(str(path), str(name))
    try:
        avg = analyse(rec, z1, tach_offset_teeth)
    except MeasurementError as exc:
        raise MeasurementError(str(exc)) from None
    # the revolutions themselves stay here: the spectrum and noise estimate hold what the
    # fit and the plots need (a long record's revolutions would be most of the answer)
    avg.per_revolution = avg.per_revolution[:0]
    rt, rx = decimate_minmax(rec.t, rec.accel, points)
    marks = rec.pulses[::rec.pulses_per_rev]
    return {"average": avg, "raw_t": rt, "raw_x": rx, "edges": marks[:max_edges],
            "n_edges": int(rec.edges.size), "fs": rec.fs, "source": rec.source,
            "speed_rpm": rec.speed_rpm, "speed_drift": rec.speed_drift,
            "speed_source": rec.speed_source, "duration_s": float(rec.t[-1])}


def analyse_upload(name, data, z1, options):
    """`analyse_bytes` with its options as one dict (a worker job takes positional arguments)."""
    return analyse_bytes(name, data, z1, **dict(options))
