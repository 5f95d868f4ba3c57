"""What a plot of the five outputs (docs/model.md section 11) shows, as plain numpy.

`frame` takes a run (its ``signals`` and ``meta``), an x unit and a visible window and
computes everything a plot shows -- the line data (full resolution, or reduced per pixel
with a peak-preserving MinMax method when the window holds too many samples), the
reference, the tooth-pair and operating-period boundaries, the T and T_n scale bars,
the y ranges and the Pearson correlations of K_d with Δa and Δv in the window.
`compare_frame` does the same for the compare view's two normalised signals.

This module imports no Bokeh: the figures that draw a frame are in
`gearcore.plotting.panels`, the still image in `gearcore.plotting.export`.
"""

from __future__ import annotations

import json
import math

import numpy as np

from ..diagnostics.correlation import pearson
from ..model.params import GearboxParams

__all__ = [
    "PANELS", "X_UNITS", "PERIOD_NAMES", "FULL_RESOLUTION_LIMIT", "POINTS_PER_WINDOW",
    "MAX_TOOTH_LINES", "MAX_TOOTH_LABELS", "SCALE_BAR_PANELS", "LINE_COLOR", "REF_COLOR",
    "TOOTH_COLOR", "COMPARE_COLOR", "BAR_COLORS", "WINDOWS", "COMPARE_NORMALISATION",
    "x_scale", "frame", "reduce_indices", "default_window", "compare_frame",
    "reference_signal", "caption_text",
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


#: The samples sent with a `margin` start and end on multiples of this many samples, so
#: two windows a hair apart (a link's window is written with six digits) send the same
#: samples: a page opened at a link draws exactly what the page that wrote it draws.
SEND_BLOCK = 256


def _sent_slice(x, w0, w1, margin):
    """The samples of the window widened by `margin` widths on each side, out to whole
    blocks of SEND_BLOCK samples (cut to the record)."""
    i0, i1 = _window_slice(x, w0 - margin * (w1 - w0), w1 + margin * (w1 - w0))
    return (i0 // SEND_BLOCK) * SEND_BLOCK, min(-(-i1 // SEND_BLOCK) * SEND_BLOCK, len(x))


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
          whole_record=False, clip=(), y_window=True, margin=None):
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
    margin : float, optional
        With `whole_record`: send only the samples of the window widened by this many
        window widths on each side, out to whole blocks of `SEND_BLOCK` samples (cut to
        the record), still every one of them; the
        y ranges and the readouts are those of the whole record as before.  A pan of up
        to `margin` windows needs no new data; beyond it the caller sends a new frame.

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
        a0, a1 = 0, len(x)  # the record the y ranges are taken from
        i0, i1 = (a0, a1) if margin is None else _sent_slice(x, w0, w1, margin)
    else:
        a0, a1 = i0, i1 = v0, v1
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
        ra0, ra1 = r0, r1  # the reference's record the y ranges are taken from
        if whole_record and len(rx) <= FULL_RESOLUTION_LIMIT:
            ra0, ra1 = 0, len(rx)
            r0, r1 = (0, len(rx)) if margin is None else _sent_slice(rx, w0, w1, margin)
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
        # only part of a record sent (`margin`): its y range from all of it
        if (a0, a1) != (i0, i1):
            y = np.asarray(sig[name][a0:a1], dtype=float)
        if ry is not None and (ra0, ra1) != (r0, r1):
            ry = (np.asarray(rs[name][ra0:ra1], dtype=float) if name != "Ad" else
                  reference_signal(reference, "Ad", meta.get("A"))[ra0:ra1])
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
