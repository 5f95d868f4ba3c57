"""Bokeh figures of the five outputs of docs/model.md section 11: K_d, Δa, Δv, K_d1 and A_d.

One module builds the panels for the dashboard (``app/views.py``) and for a
still image (`render_png`, used by the dashboard's PNG export and by the
command line), so both always draw the same thing.

The work is split in two:

- `frame` is plain numpy: from a run (its ``signals`` and ``meta``), an x unit
  and a visible window it computes everything a plot shows -- the line data
  (full resolution, or reduced per pixel with a peak-preserving MinMax
  method when the window holds too many samples), the grey reference, the
  tooth-pair and operating-period boundaries, the T and T_n scale bars, the y
  ranges and the Pearson correlations of K_d with Δa and Δv in the window.
- `PanelSet` owns the Bokeh figures, built once.  `PanelSet.apply` only
  replaces ``ColumnDataSource.data`` and range ends; figures are never rebuilt.

bokeh is an optional dependency of gearcore: only this module imports it, and
``import gearcore`` does not import this module.
"""

from __future__ import annotations

import json
import math
import os
import shutil

import numpy as np
from bokeh.core.properties import value
from bokeh.io import export_png
from bokeh.layouts import column, gridplot
from bokeh.models import (AllIndices, AllLabels, BasicTicker, BasicTickFormatter,
                          BoxInteractionHandles, BoxZoomTool, ColumnDataSource, CustomJS, Div,
                          GlyphRenderer, Grid, HoverTool, LabelSet, Legend, LegendItem, Line,
                          LinearAxis, LinearScale, PanTool, Plot, Range1d, RangeTool, ResetTool,
                          SaveTool, Segment, UnionRenderers, VSpan, WheelZoomTool)
from bokeh.models.annotations.geometry import AreaVisuals
from bokeh.plotting import figure

from .correlation import pearson
from .params import GearboxParams

__all__ = [
    "PANELS", "X_UNITS", "PERIOD_NAMES", "FULL_RESOLUTION_LIMIT", "POINTS_PER_WINDOW",
    "MAX_TOOTH_LINES", "x_scale", "frame", "pearson", "reduce_indices", "PanelSet",
    "caption_text", "render_layout", "render_png", "chromium_webdriver", "WINDOWS",
    "default_window", "compare_frame", "reference_signal", "COMPARE_NORMALISATION",
    "CompareSet",
]

#: (signal, symbol, unit, meaning) of the five panels, top to bottom.
PANELS = (
    ("Kd", "K_d", "-", "dynamic factor F/F_nom"),
    ("Da", "Δa", "m/s²", "circumferential acceleration difference"),
    ("Dv", "Δv", "m/s", "circumferential velocity difference"),
    ("Kd1", "K_d1", "-", "current dynamic factor F/F_1"),
    ("Ad", "A_d", "-", "acceleration dynamic coefficient (A + Δa r1)/(M1 + M_h)"),
)
#: x unit -> axis label.
X_UNITS = {"ms": "time t [ms]", "T": "time t/T [mesh periods]"}
#: Operating period -> label (docs/model.md 10).
PERIOD_NAMES = {1: "1 run-up", 2: "2 free rotation", 3: "3 rising load", 4: "4 constant load"}
#: A window holding at most this many samples is drawn at full resolution.
FULL_RESOLUTION_LIMIT = 20_000
#: Points per signal drawn when a window holds more samples (MinMax: a minimum and a maximum per bucket).
POINTS_PER_WINDOW = 4_000
#: Panels that carry the T and T_n scale bars (text on a canvas is costly to redraw).
SCALE_BAR_PANELS = ("Kd", "Da")
#: Tooth-pair boundaries are drawn while the window shows at most this many.
MAX_TOOTH_LINES = 150
#: Tooth numbers are written while the window shows at most this many boundaries.
MAX_TOOTH_LABELS = 40

LINE_COLOR = "#1f4e9c"
#: The pinned reference: another colour, drawn over the current run (seen where they coincide).
REF_COLOR = "#e8820c"
#: Tooth-pair boundaries: dotted purple, apart from the grey grid.
TOOTH_COLOR = "#8e44ad"
#: The second signal of the compare view.
COMPARE_COLOR = "#c0392b"
BAR_COLORS = ("#c0392b", "#1e8449")  # T, T_n


def x_scale(meta, x_unit):
    """Factor from time in s to the x unit: 1e3 for "ms", 1/T for "T" (mesh periods)."""
    if x_unit == "ms":
        return 1e3
    if x_unit == "T":
        return 1.0 / meta["T"]
    raise ValueError(f"x_unit = {x_unit!r}; allowed: 'ms' or 'T'.")


def _union(n, parts):
    """Sorted union of index arrays into range(n) (a mask: faster than np.unique here)."""
    mask = np.zeros(n, dtype=bool)
    for part in parts:
        mask[part] = True
    return np.flatnonzero(mask)


def reduce_indices(x, y, n_out):
    """Indices of at most `n_out` samples that keep the peaks of y(x) (MinMax).

    The minimum and the maximum of each of n_out/2 equal buckets of x, so every
    extreme of y survives (MinMax-LTTB, which then thins by triangle area, can drop
    the highest peak of a run).  Uses tsdownsample when it is installed, else a
    plain min/max per bucket of samples.
    """
    n = len(y)
    if n <= n_out:
        return np.arange(n)
    try:
        from tsdownsample import MinMaxDownsampler, NaNMinMaxDownsampler

        n_out -= n_out % 2  # one minimum and one maximum per bucket
        if np.isnan(y).any():
            idx = NaNMinMaxDownsampler().downsample(x, y, n_out=n_out)
        else:
            idx = MinMaxDownsampler().downsample(x, y, n_out=n_out)
        return np.asarray(idx, dtype=np.int64)
    except ImportError:  # pragma: no cover - exercised only without tsdownsample
        buckets = np.array_split(np.arange(n), max(1, n_out // 2))
        out = []
        for b in buckets:
            yb = np.where(np.isnan(y[b]), np.inf, y[b])
            out.append(b[np.argmin(yb)])
            yb = np.where(np.isnan(y[b]), -np.inf, y[b])
            out.append(b[np.argmax(yb)])
        return np.unique(np.array(out))


def _tooth_boundaries(t, tooth, tau):
    """Times at which the next tooth pair enters mesh, interpolated with tau. [s]"""
    if len(t) < 2:
        return np.empty(0)
    i = np.flatnonzero(tooth[1:] != tooth[:-1]) + 1
    if i.size == 0:
        return np.empty(0)
    before = 1.0 - tau[i - 1]
    frac = before / np.maximum(before + tau[i], 1e-12)
    return t[i - 1] + (t[i] - t[i - 1]) * np.clip(frac, 0.0, 1.0)


def _period_starts(t, period):
    """(time, period) at which each operating period after the first starts. [s]"""
    if len(t) < 2:
        return np.empty(0), np.empty(0, dtype=int)
    i = np.flatnonzero(period[1:] != period[:-1]) + 1
    return t[i], period[i].astype(int)


def _y_range(*arrays):
    vals = [a[np.isfinite(a)] for a in arrays if a is not None and len(a)]
    vals = [v for v in vals if v.size]
    if not vals:
        return -1.0, 1.0
    lo = float(min(v.min() for v in vals))
    hi = float(max(v.max() for v in vals))
    span = hi - lo
    if span <= 0:
        span = abs(hi) * 0.1 or 1.0
    # room at the top for the scale bars and labels
    return lo - 0.06 * span, hi + 0.32 * span


#: Window choices of the dashboard: name -> what it shows.
WINDOWS = {"3T": "3 mesh periods T of settled running", "rev": "one pinion revolution (z1 T)",
           "all": "the whole record"}
#: How the compare view puts two signals on one axis.
COMPARE_NORMALISATION = ("z-score over the window shown: (y - mean) / standard deviation, "
                         "so both have mean 0 and standard deviation 1 there")


def default_window(run, x_unit, kind="3T"):
    """The x interval of a window choice (`WINDOWS`) for a run, in `x_unit`.

    "3T" and "rev" start where settled running starts: the start of a steady
    record (it begins after the settling time), or, in a full run, they end at the
    end of the constant-load period.
    """
    sig, meta = run["signals"], run["meta"]
    scale = x_scale(meta, x_unit)
    t = np.asarray(sig["t"], dtype=float)
    if kind == "all" or len(t) < 2:
        return float(t[0] * scale), float(t[-1] * scale)
    if kind not in WINDOWS:
        raise ValueError(f"window = {kind!r}; allowed: {', '.join(WINDOWS)}.")
    z1 = int((run.get("params") or {}).get("z1", meta.get("z1", 0)) or 0)
    if kind == "rev" and z1 <= 0:
        raise ValueError("window = 'rev' needs z1 in the run's parameters.")
    length = meta["T"] * (3 if kind == "3T" else z1)
    period = np.asarray(sig["period"])
    if period[0] == 4:  # a steady record: from its start
        a, b = t[0], min(t[0] + length, t[-1])
    else:  # a full run: the last stretch of constant load
        a, b = max(t[-1] - length, t[0]), t[-1]
    return float(a * scale), float(b * scale)


def reference_signal(reference, name, A=None):
    """Signal `name` of a pinned run; A_d recomputed with `A` (the shown run's) if given:
    A_d = (A + Δa r1)/(M1 + M_h), so its value moves by (A - A_ref)/(M1 + M_h)."""
    rs = reference["signals"]
    y = np.asarray(rs[name], dtype=float)
    A_ref = reference["meta"].get("A")
    if name == "Ad" and A is not None and A_ref is not None and A != A_ref and "M1" in rs:
        m_in = np.asarray(rs["M1"], dtype=float) + np.asarray(rs["M_h"], dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            y = y + (float(A) - float(A_ref)) / m_in
    return y


def _zscore(y):
    ok = np.isfinite(y)
    if ok.sum() < 2:
        return np.full(y.shape, np.nan)
    sd = float(np.std(y[ok]))
    return (y - float(np.mean(y[ok]))) / (sd if sd > 0 else 1.0)


def compare_frame(run, x_unit, window, a="Kd", b="Da", reference=None, diff="Da",
                  n_out=POINTS_PER_WINDOW):
    """The compare view of a run in a window: signals `a` and `b` on one axis, each as a
    z-score over the window (`COMPARE_NORMALISATION`), their Pearson r (and the pinned
    reference's), and the difference current minus pinned of signal `diff`.

    The reference is read at the run's sample times (linear interpolation in the x
    unit; NaN where it has no samples); its A_d uses the run's A (`reference_signal`).
    """
    names = [n for n, *_ in PANELS]
    for key, v in (("a", a), ("b", b), ("diff", diff)):
        if v not in names:
            raise ValueError(f"compare: {key} = {v!r}; allowed: {', '.join(names)}.")
    sig, meta = run["signals"], run["meta"]
    scale = x_scale(meta, x_unit)
    x = np.asarray(sig["t"], dtype=float) * scale
    w0, w1 = float(window[0]), float(window[1])
    v0, v1 = _window_slice(x, w0, w1)
    xs = x[v0:v1]
    ya = np.asarray(sig[a][v0:v1], dtype=float)
    yb = np.asarray(sig[b][v0:v1], dtype=float)
    out = {"r": pearson(ya, yb), "r_ref": math.nan, "samples": int(v1 - v0), "a": a, "b": b,
           "diff_of": diff, "has_ref": reference is not None}
    za, zb = _zscore(ya), _zscore(yb)
    if len(xs) > FULL_RESOLUTION_LIMIT:
        idx = _union(len(xs), [reduce_indices(xs, za, n_out // 2), reduce_indices(xs, zb, n_out // 2)])
    else:
        idx = slice(None)
    out["overlay"] = {"x": xs[idx], "a": za[idx].astype(np.float32), "b": zb[idx].astype(np.float32)}
    d = {"x": np.empty(0), "y": np.empty(0, dtype=np.float32)}
    if reference is not None:
        rx = np.asarray(reference["signals"]["t"], dtype=float) * x_scale(reference["meta"], x_unit)
        q0, q1 = _window_slice(rx, w0, w1)
        ra = np.asarray(reference["signals"][a][q0:q1], dtype=float)
        rb = np.asarray(reference["signals"][b][q0:q1], dtype=float)
        out["r_ref"] = pearson(ra, rb)
        ry = reference_signal(reference, diff, meta.get("A"))
        inside = (xs >= rx[0]) & (xs <= rx[-1]) if len(rx) else np.zeros(len(xs), bool)
        dy = np.asarray(sig[diff][v0:v1], dtype=float) - np.interp(xs, rx, ry)
        dy[~inside] = np.nan
        didx = reduce_indices(xs, np.nan_to_num(dy), n_out) if len(xs) > FULL_RESOLUTION_LIMIT else slice(None)
        d = {"x": xs[didx], "y": dy[didx].astype(np.float32)}
    out["diff"] = d
    out["overlay_range"] = _y_range(out["overlay"]["a"], out["overlay"]["b"])
    out["diff_range"] = _y_range(d["y"]) if len(d["y"]) else (-1.0, 1.0)
    return out


def _in_window(y, x, w0, w1):
    """The part of y(x) inside [w0, w1] (None for no y)."""
    if y is None or x is None or not len(y):
        return None
    x = np.asarray(x)
    return np.asarray(y)[(x >= w0) & (x <= w1)]


def _window_slice(x, w0, w1):
    i0 = max(int(np.searchsorted(x, w0, side="left")) - 1, 0)
    i1 = min(int(np.searchsorted(x, w1, side="right")) + 1, len(x))
    return i0, i1


def _fmt_time(seconds):
    if seconds >= 1.0:
        return f"{seconds:.4g} s"
    return f"{seconds * 1e3:.4g} ms"


def _sticky(new, old):
    """Keep the old y range while the new data fits it well (fewer axis redraws while dragging)."""
    if old is None:
        return new
    # the data part of each range, without the margins that _y_range adds
    (lo, hi), (olo, ohi) = new, old
    span, ospan = (hi - lo) / 1.38, (ohi - olo) / 1.38
    dlo, dhi = lo + 0.06 * span, hi - 0.32 * span
    odlo, odhi = olo + 0.06 * ospan, ohi - 0.32 * ospan
    if dlo >= odlo and dhi <= odhi and (dhi - dlo) >= 0.6 * (odhi - odlo):
        return tuple(old)
    return new


def frame(run, x_unit="ms", window=None, reference=None, n_out=POINTS_PER_WINDOW, y_hint=None,
          whole_record=False, clip=(), y_window=True):
    """Everything the five panels show for one run in one window.

    Parameters
    ----------
    run : mapping
        ``{"signals": {name: array}, "meta": dict}`` as returned by
        ``Result.signals`` and ``Result.meta``.
    x_unit : {"ms", "T"}
        Time axis in milliseconds or in nominal mesh periods T of this run.
    window : (float, float), optional
        Visible x interval in `x_unit`; the whole run if omitted (or if it
        does not overlap the run).
    reference : mapping, optional
        A pinned run drawn in grey, in its own T when ``x_unit == "T"``.
    n_out : int
        Points per signal when the window holds more than
        `FULL_RESOLUTION_LIMIT` samples.
    y_hint : dict, optional
        Signal -> (lo, hi) of the y ranges shown now; kept while the new data
        fits them well (so axes are not redrawn on every step of a drag).
    whole_record : bool
        Send every sample of a record that holds at most `FULL_RESOLUTION_LIMIT`
        (the steady view): the window is then only the x range shown, and panning
        or zooming inside the record needs no new data.
    clip : iterable of str
        Signals whose y range is their 1st to 99th percentile in the window (not
        their extremes); ``y_clipped`` names them.
    y_window : bool
        With `whole_record`: y ranges from the data in the window (True) or from
        the whole record sent (False: steadier axes while a slider is dragged).

    The reference's A_d is drawn with the A of `run` (A_d = (A + Δa r1)/(M1 + M_h),
    shifted by (A_run - A_ref)/(M1 + M_h) of the reference), so both A_d curves
    use one A; ``stats["A"]`` and ``stats["A_ref"]`` give both constants.

    Returns
    -------
    dict
        ``lines`` (one table: ``x``, ``t_ms``, ``tooth``, ``period`` and a
        column per signal), ``refs`` (``x`` and a column per signal: the
        grey reference, empty without one), ``labels`` and ``bars`` (per
        signal: data for a ColumnDataSource), ``teeth``, ``tooth_labels``, ``periods``,
        ``overview``, ``y_ranges`` (per signal), ``extent`` and ``window``
        (x intervals), ``stats`` (Pearson r, sample count, resolution).
    """
    sig, meta = run["signals"], run["meta"]
    scale = x_scale(meta, x_unit)
    t = np.asarray(sig["t"], dtype=float)
    x = t * scale
    extent = (float(x[0]), float(x[-1])) if len(x) else (0.0, 1.0)
    if extent[1] <= extent[0]:
        extent = (extent[0], extent[0] + 1.0)
    if window is None or window[1] <= extent[0] or window[0] >= extent[1] or window[1] <= window[0]:
        window = extent
    w0, w1 = float(window[0]), float(window[1])
    v0, v1 = _window_slice(x, w0, w1)  # the samples in view (the readouts)
    if whole_record and len(x) <= FULL_RESOLUTION_LIMIT:
        i0, i1 = 0, len(x)
    else:
        i0, i1 = v0, v1
    n_win = i1 - i0
    full_res = n_win <= FULL_RESOLUTION_LIMIT
    xs = x[i0:i1]
    t_ms = (t[i0:i1] * 1e3).astype(np.float32)
    tooth = np.asarray(sig["tooth"][i0:i1], dtype=np.int16)
    period = np.asarray(sig["period"][i0:i1], dtype=np.int8)

    # One table for the five lines (one time column, sent once): at full resolution all
    # samples; else the union of each signal's peak-preserving samples.
    ys = {name: np.asarray(sig[name][i0:i1], dtype=float) for name, *_ in PANELS}
    if full_res:
        idx = slice(None)
    else:
        idx = _union(n_win, [reduce_indices(xs, ys[name], max(n_out // 2, 2)) for name, *_ in PANELS])
    lines = {"x": xs[idx].astype(np.float64), "t_ms": t_ms[idx], "tooth": tooth[idx],
             "period": period[idx]}
    refs = {"x": np.empty(0)}
    if reference is not None:
        rs = reference["signals"]
        rx = np.asarray(rs["t"], dtype=float) * x_scale(reference["meta"], x_unit)
        r0, r1 = _window_slice(rx, w0, w1)
        ref_x = rx[r0:r1]
        if whole_record and len(rx) <= FULL_RESOLUTION_LIMIT:
            r0, r1 = 0, len(rx)
        ref_x = rx[r0:r1]
        rys = {name: np.asarray(rs[name][r0:r1], dtype=float) for name, *_ in PANELS}
        # the same A for both A_d curves: A_d of the reference with the run's A
        rys["Ad"] = reference_signal(reference, "Ad", meta.get("A"))[r0:r1]
        if len(ref_x) <= FULL_RESOLUTION_LIMIT:
            ridx = slice(None)
        else:
            ridx = _union(len(ref_x), [reduce_indices(ref_x, rys[name], max(n_out // 2, 2))
                                       for name, *_ in PANELS])
        refs = {"x": ref_x[ridx].astype(np.float64)}
    y_ranges = {}
    for name, *_ in PANELS:
        y = ys[name]
        lines[name] = y[idx].astype(np.float32)
        ry = None
        if reference is not None:
            ry = rys[name]
            refs[name] = ry[ridx].astype(np.float32)
        else:
            refs[name] = np.empty(0, dtype=np.float32)
        if name in clip:
            # the 1st to 99th percentile of what is in view (both runs)
            vy = y[v0 - i0:v1 - i0]
            vals = np.concatenate([vy[np.isfinite(vy)]] + ([ry[np.isfinite(ry)]] if ry is not None else []))
            if vals.size:
                lo_p, hi_p = np.percentile(vals, [1.0, 99.0])
                y_ranges[name] = _y_range(np.array([lo_p, hi_p]))
                continue
        if whole_record and y_window and (v0, v1) != (i0, i1):
            vy = y[v0 - i0:v1 - i0]
            y_ranges[name] = _sticky(_y_range(vy, _in_window(ry, ref_x if ry is not None else None, w0, w1)),
                                     (y_hint or {}).get(name))
            continue
        y_ranges[name] = _sticky(_y_range(y, ry), (y_hint or {}).get(name))

    # tooth-pair boundaries inside the window
    tb = _tooth_boundaries(t[i0:i1], tooth, np.asarray(sig["tau"][i0:i1], dtype=float)) * scale
    tbw = tb[(tb >= w0) & (tb <= w1)]  # in view
    n_teeth_in_view = int(tbw.size)
    if (v0, v1) == (i0, i1):
        tb = tbw
    teeth_shown = tb.size <= MAX_TOOTH_LINES
    teeth = {"x": tb if teeth_shown else np.empty(0)}
    tooth_labels = {"x": np.empty(0), "y": np.empty(0), "text": []}
    if 0 < tbw.size <= MAX_TOOTH_LABELS:
        edges = np.concatenate([[w0], tbw, [w1]])
        mids = 0.5 * (edges[:-1] + edges[1:])
        # the tooth in mesh at each mid point
        k = np.clip(np.searchsorted(xs, mids), 0, max(len(xs) - 1, 0))
        lo, hi = y_ranges["Kd"]
        tooth_labels = {"x": mids, "y": np.full(mids.size, lo + 0.02 * (hi - lo)),
                        "text": [str(int(tooth[j])) for j in k]}

    # operating periods (full run)
    ps_t, ps_p = _period_starts(t, np.asarray(sig["period"]))
    ps_x = ps_t * scale
    starts = np.concatenate([[extent[0]], ps_x])
    ends = np.concatenate([ps_x, [extent[1]]])
    first = int(sig["period"][0]) if len(t) else 4
    nums = np.concatenate([[first], ps_p])
    periods = {"x": ps_x}

    # scale bars T and T_n and the labels of each panel
    T, T_n = meta["T"], meta["T_n"]
    ww = w1 - w0
    bars, labels = {}, {}
    for name in SCALE_BAR_PANELS:
        lo, hi = y_ranges[name]
        span = hi - lo
        xb = w0 + 0.015 * ww
        yT, yN = hi - 0.07 * span, hi - 0.15 * span
        bars[name] = {"x0": [xb, xb], "x1": [xb + T * scale, xb + T_n * scale], "y0": [yT, yN],
                      "y1": [yT, yN], "color": list(BAR_COLORS)}
        lx = [xb + max(T, T_n) * scale + 0.01 * ww] * 2 if max(T, T_n) * scale < 0.5 * ww else [xb, xb]
        lab = {"x": lx, "y": [yT, yN], "text": [f"T = {_fmt_time(T)}", f"T_n = {_fmt_time(T_n)}"],
               "color": list(BAR_COLORS)}
        if name == "Kd" and len(ps_x):
            vis = [(max(s, w0), min(e, w1), p) for s, e, p in zip(starts, ends, nums) if e > w0 and s < w1]
            for s, e, p in vis:
                lab["x"].append(0.5 * (s + e))
                lab["y"].append(hi - 0.25 * span)
                lab["text"].append(PERIOD_NAMES.get(int(p), str(p)))
                lab["color"].append("#555555")
        labels[name] = lab

    # overview strip: K_d over the whole run
    kd = np.asarray(sig["Kd"], dtype=float)
    oidx = reduce_indices(x, kd, 1200)
    overview = {"x": x[oidx], "y": kd[oidx].astype(np.float32)}
    o_lo, o_hi = _y_range(kd)
    overview_labels = {"x": list(0.5 * (starts + ends)) if len(ps_x) else [],
                       "y": [o_hi - 0.2 * (o_hi - o_lo)] * (len(starts) if len(ps_x) else 0),
                       "text": [PERIOD_NAMES.get(int(p), str(p)) for p in nums] if len(ps_x) else []}

    full = {k: np.asarray(sig[k][v0:v1], dtype=float) for k in ("Kd", "Da", "Dv")}
    r_ref = {"Da": math.nan, "Dv": math.nan}
    if reference is not None:
        rs = reference["signals"]
        q0, q1 = _window_slice(rx, w0, w1)
        for k in r_ref:
            r_ref[k] = pearson(np.asarray(rs["Kd"][q0:q1], dtype=float),
                               np.asarray(rs[k][q0:q1], dtype=float))
    parted = math.nan
    if "F" in sig and v1 > v0:
        # teeth parted: no force between the teeth (backlash open), docs/model.md 5
        F = np.asarray(sig["F"][v0:v1], dtype=float)
        parted = float(np.mean(F == 0.0))
    stats = {
        "r_Kd_Da": pearson(full["Kd"], full["Da"]),
        "r_Kd_Dv": pearson(full["Kd"], full["Dv"]),
        "r_ref_Kd_Da": r_ref["Da"], "r_ref_Kd_Dv": r_ref["Dv"],
        "parted": parted,
        "A": meta.get("A", math.nan),
        "A_ref": reference["meta"].get("A", math.nan) if reference is not None else math.nan,
        "samples": int(v1 - v0),
        "points": int(len(lines["x"])),
        "full_resolution": bool(full_res),
        "teeth_in_window": n_teeth_in_view,
        "teeth_shown": bool(teeth_shown),
    }
    return {
        "lines": lines, "refs": refs, "bars": bars, "labels": labels, "teeth": teeth,
        "tooth_labels": tooth_labels, "periods": periods, "overview": overview,
        "overview_labels": overview_labels, "overview_range": (o_lo, o_hi),
        "y_ranges": y_ranges, "extent": extent, "window": (w0, w1), "stats": stats,
        "x_unit": x_unit, "y_clipped": sorted(set(clip) & set(y_ranges)),
    }


class _Shared:
    """The Bokeh models without a view in the browser that the plots of one `PanelSet`
    share, and the plots built with them (instead of `bokeh.plotting.figure`, which
    gives each plot its own of every one).

    Bokeh builds a model's default of such a property when the model is made, also
    when a value is given for it (it compares the two), so a shared model is put in
    place of a default only where that saves models sent; a model's own defaults
    (a plot's toolbar, a renderer's view, a zoom tool's box) are kept and changed
    rather than replaced by new ones, which would be built beside them.
    """

    def __init__(self):
        self.scale = LinearScale()  # (each plot's frame clones it)
        self.x_ticker, self.y_ticker = BasicTicker(), BasicTicker()
        self.formatter = BasicTickFormatter()
        self.label_policy = AllLabels()
        self.filter = AllIndices()
        self.policy = UnionRenderers()
        # (Bokeh's own look; the zoom boxes are not editable, so they never show them)
        self.handles = BoxInteractionHandles(all=AreaVisuals(
            fill_color="white", fill_alpha=1.0, line_color="black", line_alpha=1.0,
            hover_fill_color="lightgray", hover_fill_alpha=1.0))

    def axis(self, ticker, **look):
        return LinearAxis(ticker=ticker, formatter=self.formatter,
                          major_label_policy=self.label_policy, axis_label_text_font_size="11px",
                          **look)

    def plot(self, *, x_axis, tools, title=None, y_ticker=None, y_label_style="italic", **kw):
        """A Plot with a y axis, an x axis if `x_axis`, both grids and `tools`."""
        tools = list(tools)
        fig = Plot(x_scale=self.scale, y_scale=self.scale,
                   toolbar_location="right" if tools else None, **kw)
        if title:
            fig.title.update(text=title, text_font_size="11px")
        else:
            fig.title = None
        fig.toolbar.update(tools=tools, logo=None)
        y_ticker = y_ticker or self.y_ticker
        fig.add_layout(self.axis(y_ticker, axis_label_text_font_style=y_label_style), "left")
        if x_axis:
            fig.add_layout(self.axis(self.x_ticker, axis_label=X_UNITS["ms"]), "below")
        fig.add_layout(Grid(dimension=0, ticker=self.x_ticker), "center")
        fig.add_layout(Grid(dimension=1, ticker=y_ticker), "center")
        return fig

    def panel_tools(self):
        """x pan, x wheel zoom (on from the start), x box zoom, box zoom, y wheel zoom,
        reset and save."""
        def box(**kw):
            tool = BoxZoomTool(**kw)
            tool.overlay.handles = self.handles
            return tool
        return [PanTool(dimensions="width"), WheelZoomTool(dimensions="width"),
                box(dimensions="width"), box(dimensions="both"), WheelZoomTool(dimensions="height"),
                ResetTool(),
                SaveTool()]

    def glyph(self, fig, source, glyph, **kw):
        """`fig.add_glyph`, the renderer's view with the shared filter."""
        r = GlyphRenderer(data_source=source, glyph=glyph, **kw)
        r.view.filter = self.filter
        fig.renderers.append(r)
        return r


class PanelSet:
    """The five linked panels (and an optional overview strip), built once.

    Parameters
    ----------
    width : int, optional
        Fixed width in pixels; stretch to the container if omitted.
    panel_height : int
        Height of each of the five panels. [px]
    overview : bool
        Add the overview strip with a range tool that picks the zoom window.
    interactive : bool
        Tools and hover (off for still images).
    """

    def __init__(self, width=None, panel_height=150, overview=True, interactive=True):
        sizing = {"sizing_mode": "stretch_width"} if width is None else {"width": width}
        self.x_range = Range1d(0.0, 1.0, name="x_range")
        self.sources = {}
        self.figures = {}
        self.hovers = []
        self.teeth = ColumnDataSource({"x": []}, name="teeth")
        self.periods = ColumnDataSource({"x": []}, name="periods")
        self.tooth_labels = ColumnDataSource({"x": [], "y": [], "text": []}, name="tooth-labels")
        # one table for the five lines and one for the reference: the time column is sent once,
        # and while only the values change (a slider drag) only they are sent
        names = [n for n, *_ in PANELS]
        self.lines = ColumnDataSource({k: [] for k in ["x", "t_ms", "tooth", "period", *names]},
                                      name="lines")
        self.refs = ColumnDataSource({k: [] for k in ["x", *names]}, name="refs")
        self._toggled = []  # (renderer, what it shows)
        self._ylabels = {}
        self._ref_item = None  # the legend's entry of the reference (still images only)
        # Every Bokeh model costs the server some 2 ms per page (its properties' defaults,
        # the document's index, sending it), so the panels are assembled from Plot directly
        # and share every model that has no view in the browser: one scale (each plot
        # clones it), one ticker per axis kind, one tick formatter and label policy, one
        # filter of the renderers' views, one look of the zoom boxes' handles.  The four
        # upper panels have no x axis at all (their x grid takes the shared ticker): the
        # time axis is the bottom panel's.
        sh = _Shared()
        for k, (name, sym, unit, meaning) in enumerate(PANELS):
            last = k == len(PANELS) - 1
            # No titles and one shared time axis at the bottom: every text a plot draws is
            # re-styled on each redraw, and that is most of the cost of an update in a browser.
            fig = sh.plot(height=panel_height + (30 if last else 0), x_range=self.x_range,
                          y_range=Range1d(-1, 1), name=f"fig-{name}", output_backend="canvas",
                          min_border_left=70, min_border_top=4, min_border_bottom=4,
                          title=f"{sym}: {meaning}" if not interactive else None,
                          x_axis=last or not interactive, tools=sh.panel_tools() if interactive else (),
                          y_label_style="normal",
                          **sizing)
            fig.yaxis.axis_label = self._ylabels[name] = f"{sym} [{unit}]"
            bars = ColumnDataSource({"x0": [], "x1": [], "y0": [], "y1": [], "color": []},
                                    name=f"{name}-bars")
            labels = ColumnDataSource({"x": [], "y": [], "text": [], "color": []},
                                      name=f"{name}-labels")
            # renderers with nothing to show are hidden: hidden renderers cost no redraw.
            # A glyph's selection and muted looks are left to the browser ("auto"):
            # figure.line and friends build both as models of their own, and every model
            # makes the page dearer to build, send and load.
            r_teeth = sh.glyph(fig, self.teeth, VSpan(x="x", line_color=TOOTH_COLOR, line_alpha=0.7,
                                                      line_width=1, line_dash=[2, 3]),
                               visible=False)
            r_periods = sh.glyph(fig, self.periods, VSpan(x="x", line_color="#555555", line_width=2,
                                                          line_dash="dashed"), visible=False)
            # width 1, opaque: wider or translucent lines are much slower to draw in software
            r_line = sh.glyph(fig, self.lines, Line(x="x", y=name, line_color=LINE_COLOR, line_width=1))
            # the reference over the current run: where both coincide it is the one seen
            r_ref = sh.glyph(fig, self.refs, Line(x="x", y=name, line_color=REF_COLOR, line_width=1),
                             visible=False)
            self._toggled.append((r_teeth, "teeth"))
            self._toggled.append((r_periods, "periods"))
            self._toggled.append((r_ref, "ref"))
            if name in SCALE_BAR_PANELS:
                sh.glyph(fig, bars, Segment(x0="x0", y0="y0", x1="x1", y1="y1",
                                            line_color={"field": "color"}, line_width=3))
                fig.add_layout(LabelSet(x="x", y="y", text="text", source=labels,
                                        text_color="color", text_font_size="10px", y_offset=-6,
                                        x_offset=2))
            if name == "Kd":
                fig.add_layout(LabelSet(x="x", y="y", text="text", source=self.tooth_labels,
                                        text_font_size="9px", text_color="#777777",
                                        text_align="center"))
            if name == "Kd" and not interactive:
                # still images only: Bokeh's legend is made of page elements that it rebuilds
                # on every redraw, which makes each redraw of the page's plots recompute the
                # page's styles; the page says what grey means in the line under its plots
                self._ref_item = LegendItem(label="reference (pinned)", renderers=[r_ref],
                                            visible=False)
                legend = Legend(items=[LegendItem(label="current run", renderers=[r_line]),
                                       self._ref_item],
                                location="top_right", background_fill_alpha=0.6,
                                label_text_font_size="10px", padding=2, spacing=0, margin=4)
                fig.add_layout(legend)
            if interactive:
                hover = HoverTool(renderers=[r_line], mode="vline",
                                  tooltips=self._tooltips(name, sym, unit, "ms"))
                fig.add_tools(hover)
                self.hovers.append((hover, name, sym, unit))
            self.sources[name] = {"bars": bars, "labels": labels}
            self.figures[name] = fig
        figs = [self.figures[name] for name, *_ in PANELS]
        self.overview = None
        self.overview_source = None
        if overview:
            self.overview_source = ColumnDataSource({"x": [], "y": []}, name="overview")
            self.overview_labels = ColumnDataSource({"x": [], "y": [], "text": []},
                                                    name="overview-labels")
            rt = RangeTool(x_range=self.x_range)
            rt.overlay.fill_color = "#1f4e9c"
            rt.overlay.fill_alpha = 0.18
            rt.overlay.line_color = "#1f4e9c"
            rt.overlay.line_width = 2
            ov = sh.plot(height=110, x_range=Range1d(0, 1), y_range=Range1d(-1, 1),
                         name="overview-fig", min_border_left=70,
                         title="Overview of the whole record (K_d): drag or resize the shaded "
                               "window, or click to move it there",
                         x_axis=True, y_ticker=BasicTicker(desired_num_ticks=2), tools=[rt],
                         **sizing)
            ov.yaxis.axis_label = "K_d [-]"
            sh.glyph(ov, self.overview_source, Line(x="x", y="y", line_color=LINE_COLOR, line_width=1))
            sh.glyph(ov, self.periods, VSpan(x="x", line_color="#555555", line_width=2, line_dash="dashed"))
            ov.add_layout(LabelSet(x="x", y="y", text="text", source=self.overview_labels,
                                   text_font_size="10px", text_align="center", text_color="#555555"))
            # a click moves the window there (same width): a window of a few mesh periods
            # in a long record is only a few pixels wide in the strip
            ov.js_on_event("tap", CustomJS(args={"r": self.x_range}, code="""
                const w = r.end - r.start, x = cb_obj.x
                r.setv({start: x - w / 2, end: x + w / 2})"""))
            self.overview = ov
        # The strip is the grid's last row, always shown (the steady record or the full run).
        # Not hidden: a hidden figure keeps the browser's document from ever reporting itself
        # ready; not a layout of its own either: a second plot layout beside the grid inside
        # Panel's Tabs keeps the grid's side panels from ever finishing, with the same effect.
        # the strip first: at a laptop's height it is seen without scrolling
        rows = ([[self.overview]] if overview else []) + [[f] for f in figs]
        # one selection policy for every source (none is selected from: a policy of its own
        # each would be models for nothing)
        plots = figs + ([self.overview] if overview else [])
        sources = {r.data_source for f in plots for r in f.renderers}
        sources |= {a.source for f in plots for a in f.center if isinstance(a, LabelSet)}
        for source in sources:
            source.selection_policy = sh.policy
        self.grid = gridplot(rows, merge_tools=True, toolbar_location="right" if interactive else None,
                             **sizing)
        if interactive:
            # mouse-wheel zoom on x is on from the start: each plot's own toolbar (which
            # takes its events) and the grid's merged one (which shows the choice)
            for fig in figs:
                fig.toolbar.active_scroll = next(t for t in fig.toolbar.tools if isinstance(
                    t, WheelZoomTool) and t.dimensions == "width")
            for tool in self.grid.toolbar.tools:
                inner = getattr(tool, "tools", [tool])
                if inner and isinstance(inner[0], WheelZoomTool) and inner[0].dimensions == "width":
                    self.grid.toolbar.active_scroll = tool
                    break
        self.layout = self.grid
        self._x_unit = "ms"

    @staticmethod
    def _tooltips(name, sym, unit, x_unit):
        tips = [("t", "@t_ms{0.000} ms")]
        if x_unit == "T":
            tips.append(("t/T", "@x{0.000}"))
        u = "" if unit in ("", "-") else f" {unit}"  # dimensionless: no dangling unit
        tips += [(sym, f"@{{{name}}}{{0.0000}}{u}"), ("tooth", "@tooth"), ("period", "@period")]
        return tips

    def set_x_unit(self, x_unit):
        """Change the axis label and hover of the time axis (no data change)."""
        if x_unit == self._x_unit:
            return
        self._x_unit = x_unit
        for fig in self.figures.values():
            fig.xaxis.axis_label = X_UNITS[x_unit]
        if self.overview is not None:
            self.overview.xaxis.axis_label = X_UNITS[x_unit]
        for hover, name, sym, unit in self.hovers:
            hover.tooltips = self._tooltips(name, sym, unit, x_unit)

    def apply(self, fr, *, set_window=True):
        """Show a `frame` on the five panels: replace source data and range ends only.

        The overview strip is updated apart, by `apply_overview`.
        """
        self.set_x_unit(fr["x_unit"])
        _set_columns(self.lines, fr["lines"])
        _set_columns(self.refs, fr["refs"])
        for name, *_ in PANELS:
            s = self.sources[name]
            if name in SCALE_BAR_PANELS:
                _set(s["bars"], fr["bars"][name])
                _set(s["labels"], fr["labels"][name])
            lo, hi = fr["y_ranges"][name]
            fig = self.figures[name]
            fig.y_range.update(start=lo, end=hi)
            label = self._ylabels[name] + (" · y: 1st–99th pct" if name in fr.get("y_clipped", ()) else "")
            if fig.yaxis[0].axis_label != label:
                fig.yaxis.axis_label = label
        has_ref = bool(len(fr["refs"]["x"]))
        if self._ref_item is not None and self._ref_item.visible != has_ref:
            self._ref_item.visible = has_ref
        shown = {"ref": has_ref, "teeth": bool(len(fr["teeth"]["x"])),
                 "periods": bool(len(fr["periods"]["x"]))}
        for renderer, what in self._toggled:
            if renderer.visible != shown[what]:
                renderer.visible = shown[what]
        _set(self.teeth, fr["teeth"])
        _set(self.tooth_labels, fr["tooth_labels"])
        _set(self.periods, fr["periods"])
        if set_window:
            e0, e1 = fr["extent"]
            w0, w1 = fr["window"]
            # (no bounds: bounds of the old unit would clamp the new window on the way)
            self.x_range.update(start=w0, end=w1, reset_start=e0, reset_end=e1)

    def apply_overview(self, fr):
        """Show the overview strip of a `frame` (K_d over the whole run, the period labels)."""
        if self.overview is not None:
            _set_columns(self.overview_source, fr["overview"])
            _set(self.overview_labels, fr["overview_labels"])
            e0, e1 = fr["extent"]
            self.overview.x_range.update(start=e0, end=e1)
            lo, hi = fr["overview_range"]
            self.overview.y_range.update(start=lo, end=hi)


class CompareSet:
    """The compare view: two signals as z-scores on one plot, and current minus pinned.

    ``x_range``: the range to share (the five panels'), so the window is the same.
    `apply` takes a `compare_frame`.
    """

    def __init__(self, x_range, height=260, diff_height=200):
        sizing = {"sizing_mode": "stretch_width"}
        tools = "xpan,xwheel_zoom,xbox_zoom,reset,save"
        self.x_range = x_range
        self.overlay = ColumnDataSource({"x": [], "a": [], "b": []}, name="compare")
        self.diff = ColumnDataSource({"x": [], "y": []}, name="compare-diff")
        self.fig = figure(height=height, x_range=x_range, y_range=Range1d(-3, 3), tools=tools,
                          name="fig-compare", min_border_left=70, output_backend="canvas", **sizing)
        self.fig.yaxis.axis_label = "z-score [-] (mean 0, sd 1 in the window)"
        self.r_a = self.fig.add_glyph(self.overlay, Line(x="x", y="a", line_color=LINE_COLOR, line_width=1))
        self.r_b = self.fig.add_glyph(self.overlay, Line(x="x", y="b", line_color=COMPARE_COLOR,
                                                         line_width=1))
        self.legend = Legend(items=[LegendItem(label="K_d", renderers=[self.r_a]),
                                    LegendItem(label="Δa", renderers=[self.r_b])],
                             location="top_right", background_fill_alpha=0.7,
                             label_text_font_size="11px", padding=2, spacing=0, margin=4)
        self.fig.add_layout(self.legend)
        self.dfig = figure(height=diff_height, x_range=x_range, y_range=Range1d(-1, 1), tools=tools,
                           name="fig-compare-diff", min_border_left=70, output_backend="canvas",
                           **sizing)
        self.dfig.add_glyph(self.diff, Line(x="x", y="y", line_color="#117a65", line_width=1))
        for f in (self.fig, self.dfig):
            f.toolbar.logo = None
            f.toolbar.active_scroll = f.select_one({"type": WheelZoomTool})
            f.xaxis.axis_label = X_UNITS["ms"]
            f.xaxis.axis_label_text_font_size = "11px"
            f.yaxis.axis_label_text_font_size = "11px"
            f.title.text_font_size = "11px"
        self.layout = column(self.fig, self.dfig, **sizing)

    @staticmethod
    def _label_text(item):
        label = item.label
        if isinstance(label, dict):
            return label.get("value")
        return getattr(label, "value", label)

    def apply(self, cf, x_unit):
        sym = {n: sy for n, sy, *_ in PANELS}
        unit = {n: u for n, _, u, *_ in PANELS}
        _set_columns(self.overlay, cf["overlay"])
        _set_columns(self.diff, cf["diff"])
        lo, hi = cf["overlay_range"]
        self.fig.y_range.update(start=lo, end=hi)
        lo, hi = cf["diff_range"]
        self.dfig.y_range.update(start=lo, end=hi)
        a, b, d = cf["a"], cf["b"], cf["diff_of"]
        la, lb = f"{sym[a]} (z-score)", f"{sym[b]} (z-score)"
        if [self._label_text(it) for it in self.legend.items] != [la, lb]:
            self.legend.items[0].label = value(la)  # a text, not a column name
            self.legend.items[1].label = value(lb)
        title = (f"{sym[a]} and {sym[b]} over the window shown, each normalised: "
                 "(y - mean)/standard deviation")
        if self.fig.title.text != title:
            self.fig.title.text = title
        dtitle = (f"Difference current - pinned reference of {sym[d]}" if cf["has_ref"] else
                  f"Difference current - pinned reference of {sym[d]}: pin a reference first "
                  "(Pin as reference)")
        if self.dfig.title.text != dtitle:
            self.dfig.title.text = dtitle
        ylab = f"Δ{sym[d]} [{unit[d]}]" if not sym[d].startswith("Δ") else f"{sym[d]} difference [{unit[d]}]"
        if self.dfig.yaxis[0].axis_label != ylab:
            self.dfig.yaxis.axis_label = ylab
        for f in (self.fig, self.dfig):
            if f.xaxis[0].axis_label != X_UNITS[x_unit]:
                f.xaxis.axis_label = X_UNITS[x_unit]


def _same(a, b, exact=False):
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        return False
    if exact:
        return bool(np.array_equal(a, b, equal_nan=a.dtype.kind in "fc" and b.dtype.kind in "fc"))
    if a.dtype.kind in "fc" and b.dtype.kind in "fc":
        return bool(np.allclose(a, b, rtol=1e-9, atol=0.0, equal_nan=True))
    return bool(np.array_equal(a, b))


def _set_columns(source, data):
    """Replace a table's data, sending only the columns that changed (all if the length did).

    Returns the names of the columns sent.
    """
    old = source.data
    if set(old) != set(data) or any(len(old[k]) != len(data[k]) for k in data):
        source.data = data
        return list(data)
    changed = {k: v for k, v in data.items() if not _same(old[k], v, exact=True)}
    if changed:
        source.data.update(changed)
    return list(changed)


def _set(source, data, limit=2000):
    """Replace a small source's data only if it changed (each change costs a redraw)."""
    old = source.data
    if set(old) == set(data) and all(len(old[k]) == len(data[k]) for k in data) and \
            all(len(data[k]) <= limit for k in data) and all(_same(old[k], data[k]) for k in data):
        return False
    source.data = data
    return True


def caption_text(meta, params, scenario=None):
    """One paragraph naming every parameter (changed ones marked with *) and the key results."""

    parts = []
    for name in GearboxParams.names():
        if name not in params:
            continue
        v = params[name]
        unit = GearboxParams.unit(name)
        default = GearboxParams.param[name].default
        mark = "*" if v != default else ""
        if isinstance(v, float):
            vs = f"{v:.6g}"
        elif isinstance(v, list):
            vs = json.dumps(v) if v else "none"
        else:
            vs = str(v)
        u = "" if unit in ("", "-") else f" {unit}"
        parts.append(f"{mark}{name} = {vs}{u}")
    head = (f"gearcore, {scenario or meta.get('scenario', '')} run: f_mesh = {meta['f_mesh']:.4g} Hz, "
            f"f_n = {meta['f_n']:.4g} Hz, N = {meta['N']:.3g}, T = {meta['T'] * 1e3:.4g} ms, "
            f"T_n = {meta['T_n'] * 1e3:.4g} ms, A = {meta.get('A', float('nan')):.4g} N m.")
    return head, "Parameters (* = changed from the defaults): " + "; ".join(parts) + "."


def render_layout(run, x_unit="ms", window=None, reference=None, width=1400, panel_height=170):
    """A still layout: a caption of the parameters above the five panels."""
    ps = PanelSet(width=width, panel_height=panel_height, overview=False, interactive=False)
    ps.apply(frame(run, x_unit, window, reference, n_out=2 * width))
    head, body = caption_text(run["meta"], run["params"], run["meta"].get("scenario"))
    div = Div(text=f"<div style='font: 12px sans-serif; width: {width - 20}px'><b>{head}</b><br>"
                   f"<span style='font-size: 10.5px'>{body}</span></div>", width=width)
    return column(div, ps.grid, width=width)


def chromium_webdriver():
    """A headless Chromium driven by selenium and chromedriver (Debian's by default).

    The browser and driver are taken from ``$GEARCORE_CHROMIUM`` and
    ``$GEARCORE_CHROMEDRIVER`` or found on ``PATH`` as chromium / chromedriver.
    """

    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    binary = os.environ.get("GEARCORE_CHROMIUM") or shutil.which("chromium") or shutil.which(
        "chromium-browser") or shutil.which("google-chrome")
    driver = os.environ.get("GEARCORE_CHROMEDRIVER") or shutil.which("chromedriver")
    if not binary or not driver:
        raise RuntimeError("PNG export needs Chromium and chromedriver (Debian: apt-get install "
                           "chromium chromium-driver).")
    opts = webdriver.ChromeOptions()
    opts.binary_location = binary
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--disable-background-networking", "--disable-component-update", "--no-first-run",
                "--hide-scrollbars", "--force-device-scale-factor=1", "--window-size=1600,1400"):
        opts.add_argument(arg)
    return webdriver.Chrome(service=Service(executable_path=driver), options=opts)


def render_png(run, path, x_unit="ms", window=None, reference=None, width=1400, webdriver=None,
               timeout=30):
    """Save the five panels with a caption of the parameters as one PNG file.

    Parameters
    ----------
    run : mapping
        ``{"signals", "meta", "params"}`` (``params`` as ``GearboxParams.to_dict()``).
    path : str or path-like
        Where to write the PNG.
    webdriver : selenium WebDriver, optional
        A driver to reuse; a headless Chromium is started (and stopped) if omitted.
    """
    return save_png(render_layout(run, x_unit, window, reference, width), path, webdriver, timeout)


def save_png(layout, path, webdriver=None, timeout=30):
    """Write a Bokeh layout as a PNG through headless Chromium; returns the path.

    ``webdriver``: a selenium WebDriver to reuse; one is started (and stopped) if omitted.
    """

    own = webdriver is None
    driver = chromium_webdriver() if own else webdriver
    try:
        export_png(layout, filename=str(path), webdriver=driver, timeout=timeout)
    finally:
        if own:
            driver.quit()
    return path
