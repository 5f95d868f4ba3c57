"""The measures of the claims of Bartelmus's paper.

W. Bartelmus, "Transformation of gear inter-teeth forces into acceleration and
velocity".  docs/paper.md sets each of our figures beside the paper's and
gives the numbers measured here ("How we measure"); tests/test_paper_claims.py
asserts them.  `measure_all` computes every number docs/paper.md quotes.  The
figures' parameter sets and panels are data in `gearcore.model.figures` (re-exported
here).
"""

from __future__ import annotations

import math

import numpy as np

from ..diagnostics.correlation import pearson
from ..model.figures import FAULTY_TOOTH, FIGURE_PRESETS
from ..model.geometry import mesh_frequency
from ..model.modal import modes
from ..model.params import GearboxParams, preset
from ..model.simulate import simulate

__all__ = [
    "IMPULSE_RUN", "mesh_periods", "synchronous_matrix", "tooth_spread", "impulse_onsets", "impulse_clarity",
    "tooth_map", "fault_extent", "fault_fidelity", "peak_sweep", "line_spectrum",
    "mesh_and_natural_peaks", "runup_swing", "measure_all", "COUPLING_DAMPINGS",
    "damping_impedance", "coupling_damping_likeness",
]


# ---------------------------------------------------------------------------
# Measures of the paper's claims (docs/paper.md, "How we measure")
# ---------------------------------------------------------------------------

def mesh_periods(result):
    """Index of the mesh period (tooth-pair passage) of every sample, counted from 0.

    A new mesh period starts where the tooth in mesh changes, so the count
    follows the pinion's real rotation, not the nominal period T.
    """
    tooth = np.asarray(result.tooth)
    return np.concatenate([[0], np.cumsum(tooth[1:] != tooth[:-1])])


def synchronous_matrix(result, signal, n=128):
    """Each complete mesh period of `signal` resampled on a common tau grid.

    Returns
    -------
    X : ndarray (periods, n)
        Row j is mesh period j, interpolated at tau = (k + 0.5)/n.
    teeth : ndarray (periods,)
        The pinion tooth in mesh in each row.
    """
    seg = mesh_periods(result)
    grid = (np.arange(n) + 0.5) / n
    y = np.asarray(result[signal], dtype=float)
    tau = np.asarray(result.tau, dtype=float)
    rows, teeth = [], []
    for q in np.unique(seg)[1:-1]:  # the first and last periods are incomplete
        m = seg == q
        rows.append(np.interp(grid, tau[m], y[m]))
        teeth.append(int(result.tooth[m][0]))
    return np.array(rows), np.array(teeth)


def tooth_spread(result, signal):
    """Tooth-to-tooth spread of a signal: its scatter about the average mesh period. [-]

    rms over teeth and tau of (x_j(tau) - mean_j x_j(tau)), divided by the rms
    of the average period's own variation.  0 for identical teeth.
    """
    X, _ = synchronous_matrix(result, signal)
    mean = X.mean(axis=0)
    return float(np.sqrt(np.mean((X - mean) ** 2)) / np.sqrt(np.mean((mean - mean.mean()) ** 2)))


#: Sample grid of the runs that locate the error's impulses: fine enough (1024
#: samples per mesh period) that a kink stands far above the curvature of the
#: ringing at T_n.
IMPULSE_RUN = {"samples_per_mesh": 1024, "show_mesh": 20}


def impulse_onsets(with_error, without_error, signal="Da", min_gap=0.1):
    """Where, inside the mesh period, the error's impulses start.

    The part of `signal` due to the error is the difference of two runs that
    differ only in the error.  Each corner of the error function puts a kink
    in it (a sudden change of slope) from which a burst of ringing at T_n
    starts; the kink shows as the largest second difference.  In every
    complete mesh period the sample of largest |second difference| gives the
    first onset, the largest one at least `min_gap` away (around the circle)
    the second.

    Returns
    -------
    ndarray (periods, 2)
        The two onsets' tau, sorted, per mesh period. [-]
    """
    d = np.asarray(with_error[signal], dtype=float) - np.asarray(without_error[signal], dtype=float)
    d2 = np.zeros_like(d)
    d2[1:-1] = np.abs(d[2:] - 2 * d[1:-1] + d[:-2])
    seg = mesh_periods(with_error)
    tau = np.asarray(with_error.tau, dtype=float)
    out = []
    for q in np.unique(seg)[1:-1]:
        idx = np.flatnonzero(seg == q)
        # include the sample just before the period: a kink at tau = 0 may peak there
        idx = np.concatenate([[idx[0] - 1], idx])
        k1 = idx[np.argmax(d2[idx])]
        t1 = tau[k1] % 1.0
        dist = np.abs(((tau[idx] - t1) + 0.5) % 1.0 - 0.5)
        cand = idx[dist >= min_gap]
        k2 = cand[np.argmax(d2[cand])]
        t2 = tau[k2] % 1.0
        pair = sorted([_wrap(t1), _wrap(t2)])
        out.append(pair)
    return np.array(out)


def impulse_clarity(with_error, without_error, signal, a, window=0.08, n=256):
    """How clearly `signal` shows the error function's two impulses: height over the rest.

    The error's part of the signal (the difference of two runs that differ only in the
    error) is averaged over the complete mesh periods on a tau grid of `n` points, its
    median taken off.  The impulse height is its largest magnitude within `window` after
    each corner of the error function (tau = 0 and tau = a); the rest is its rms over
    the rest of the period.  A signal that merely follows the error's triangle has a
    ratio near 1-2; one in which each corner starts a burst stands far above 1.

    Returns
    -------
    float
        The smaller of the two impulses' heights over the rest. [-]
    """
    d = np.asarray(with_error[signal], dtype=float) - np.asarray(without_error[signal], dtype=float)
    seg = mesh_periods(with_error)
    tau = np.asarray(with_error.tau, dtype=float)
    grid = (np.arange(n) + 0.5) / n
    rows = []
    for q in np.unique(seg)[1:-1]:
        m = seg == q
        rows.append(np.interp(grid, tau[m], d[m]))
    mean = np.mean(rows, axis=0)
    mean = np.abs(mean - np.median(mean))
    heights, near = [], np.zeros(n, dtype=bool)
    for corner in (0.0, a):
        w = ((grid - corner) % 1.0) < window
        near |= w
        heights.append(float(mean[w].max()))
    rest = float(np.sqrt(np.mean(mean[~near] ** 2)))
    return min(heights) / rest if rest > 0 else math.inf


def _wrap(t):
    """tau in [-0.05, 0.95): a kink just before the period start counts as tau = 0."""
    return t - 1.0 if t >= 0.95 else t


def tooth_map(result, reference, signal):
    """Per mesh period: how far `signal` departs from the healthy `reference`. [-]

    The largest |x - x_ref| in each mesh period, divided by the peak-to-peak
    value of x_ref over the whole run (its normal swing).

    Returns
    -------
    dev : ndarray (periods,)
    teeth : ndarray (periods,)
        The tooth in mesh in each period.
    """
    x = np.asarray(result[signal], dtype=float)
    xr = np.asarray(reference[signal], dtype=float)
    swing = float(np.nanmax(xr) - np.nanmin(xr))
    seg = mesh_periods(result)
    qs = np.unique(seg)
    dev = np.array([np.nanmax(np.abs(x[seg == q] - xr[seg == q])) for q in qs]) / swing
    teeth = np.array([np.bincount(np.asarray(result.tooth[seg == q], dtype=np.int64)).argmax()
                      for q in qs])
    return dev, teeth


def fault_extent(result, reference, signal, tooth=FAULTY_TOOTH, threshold=0.1):
    """Number of mesh periods around one pass of the faulty tooth that are disturbed.

    A period is disturbed when `tooth_map` exceeds `threshold` (10 % of the
    healthy swing).  Counted over the window from 3 periods before to 16
    after each complete pass of `tooth`; the largest count over the passes.
    """
    dev, teeth = tooth_map(result, reference, signal)
    counts = []
    for j in np.flatnonzero(teeth == tooth):
        if j - 3 < 0 or j + 16 >= len(dev):
            continue
        counts.append(int(np.sum(dev[j - 3:j + 17] > threshold)))
    return max(counts)


def fault_fidelity(result, signal, image_of, tooth=FAULTY_TOOTH):
    """Pearson r of `signal` with the signal it should image, around the faulty tooth. [-]

    K_d1 should image K_d, A_d should image Δa: they differ only by the division
    by the input moment.  Computed over the mesh periods tooth-1 .. tooth+2 of
    every complete pass.
    """
    seg = mesh_periods(result)
    teeth_of = {}
    for q in np.unique(seg):
        teeth_of[q] = int(result.tooth[seg == q][0])
    passes = [q for q, k in teeth_of.items() if k == tooth and q - 1 in teeth_of and q + 2 in teeth_of]
    mask = np.zeros(len(seg), dtype=bool)
    for q in passes:
        mask |= (seg >= q - 1) & (seg <= q + 2)
    return pearson(np.asarray(result[signal])[mask], np.asarray(result[image_of])[mask])


def peak_sweep(name="fig5"):
    """The sweep of a preset (fig5): {mode label: (values, peak K_d)}."""
    entry = FIGURE_PRESETS[name]
    sw = entry["sweep"]
    out = {}
    for mode in sw["modes"]:
        peaks = []
        for v in sw["values"]:
            over = dict(sw.get("overrides", {}))
            over.update(mode["params"])
            over[sw["param"]] = mode["sign"] * float(v)
            r = simulate(preset(name), entry["scenario"], **over)
            peaks.append(float(np.max(r.Kd)))
        out[mode["label"]] = (np.asarray(sw["values"], dtype=float), np.array(peaks))
    return out


def line_spectrum(result, signal):
    """One-sided amplitude spectrum (Hann window) of a signal's samples. (f [Hz], |X|)"""
    y = np.asarray(result[signal], dtype=float)
    y = y - y.mean()
    w = np.hanning(y.size)
    amp = np.abs(np.fft.rfft(y * w)) * 2.0 / w.sum()
    f = np.fft.rfftfreq(y.size, float(result.t[1] - result.t[0]))
    return f, amp


def mesh_and_natural_peaks(result, signal, period=1, f_max=5000.0):
    """The mesh line and the natural-frequency content of one operating period's spectrum.

    The mesh frequency is taken from the pinion speed in the second half of the
    period (in period 1 the gear idles there after the run-up).  The band
    "above the mesh" runs from 1.5 f_mesh to `f_max`.

    Returns
    -------
    dict
        ``f_mesh`` [Hz]; ``mesh_prominence``: the amplitude at the mesh
        frequency over the median amplitude within ±100 Hz of it [-];
        ``f_peak``: frequency of the largest amplitude in the band [Hz];
        ``peak_over_mesh``: that amplitude over the mesh line's [-];
        ``f_rms``: the band's power-weighted rms frequency
        sqrt(sum f^2 |X|^2 / sum |X|^2), where its energy is centred [Hz];
        ``f_n`` [Hz].
    """
    sel = result.select(period=period)
    t0, t1 = float(sel.t[0]), float(sel.t[-1])
    late = sel.select(t_min=0.5 * (t0 + t1))
    z1 = result.params.z1
    f_mesh = float(mesh_frequency(np.mean(late.w2), z1))
    f, amp = line_spectrum(sel, signal)
    df = f[1] - f[0]
    near = np.abs(f - f_mesh) <= max(2.0, 2 * df)
    a_mesh = float(amp[near].max())
    around = (np.abs(f - f_mesh) <= 100.0) & ~near
    prominence = a_mesh / float(np.median(amp[around]))
    band = (f >= 1.5 * f_mesh) & (f <= f_max)
    k = np.argmax(amp[band])
    power = amp[band] ** 2
    f_rms = math.sqrt(float(np.sum(f[band] ** 2 * power) / np.sum(power)))
    return {"f_mesh": f_mesh, "mesh_prominence": prominence, "f_peak": float(f[band][k]),
            "peak_over_mesh": float(amp[band][k]) / a_mesh, "f_rms": f_rms,
            "f_n": float(result.meta["f_n"])}


def runup_swing(result, t0=0.02, t1=0.2):
    """The motor's speed swing during the run-up: (frequency [Hz], rms [rad/s]).

    The motor speed w1 between `t0` and `t1` (s) minus a fitted parabola (the
    run-up itself); the frequency of its largest spectral component above 20 Hz.
    """
    s = result.select(t_min=t0, t_max=t1)
    t, w = np.asarray(s.t), np.asarray(s.w1)
    resid = w - np.polyval(np.polyfit(t, w, 2), t)
    f = np.fft.rfftfreq(resid.size, float(t[1] - t[0]))
    amp = np.abs(np.fft.rfft(resid * np.hanning(resid.size)))
    band = f > 20.0
    return float(f[band][np.argmax(amp[band])]), float(np.sqrt(np.mean(resid ** 2)))


#: Coupling dampings of the likeness curve [N m s/rad]: 0, the paper's 50, and a log grid
#: to 1e5 (C_s's upper bound), denser around the least likeness.
COUPLING_DAMPINGS = (0.0, 5.0, 20.0, 50.0, 100.0, 200.0, 300.0, 400.0, 500.0, 600.0, 733.0,
                     850.0, 1000.0, 1300.0, 2000.0, 3000.0, 5000.0, 1e4, 2e4, 5e4, 1e5)


def damping_impedance(params):
    """The coupling damping that matches the pinion's impedance at the mesh mode. [N m s/rad]

    A damper C_s between motor and pinion passes the pinion's mesh-mode vibration to
    the motor side as much as the pinion's own inertia holds it when C_s = 2 pi f_n
    I_1p (the pinion's impedance |Z| = omega_n I_1p): far below that the coupling
    barely touches the mesh vibration, far above it the motor rotor moves with the
    pinion (a rigid coupling), and near it the coupling draws most energy out of the
    mesh mode at the rate of the pinion's own velocity, not in step with the force.
    """
    return 2.0 * math.pi * modes(params).f_n * params.I_1p


def coupling_damping_likeness(params=None, values=COUPLING_DAMPINGS, scenario="steady"):
    """r(K_d, Δa) and r(K_d, Δv) against the coupling damping C_s (steady runs).

    Returns
    -------
    dict
        ``C_s`` (the values), ``r_Kd_Da``, ``r_Kd_Dv`` (lists), ``least`` (the C_s of the
        least |r(K_d, Δa)|, refined by a parabola through the three grid points around the
        grid's least, in log C_s) and ``estimate`` (`damping_impedance`).
    """
    p = GearboxParams() if params is None else params
    r_da, r_dv = [], []
    for cs in values:
        r = simulate(p, scenario, C_s=float(cs))
        if scenario == "full":
            r = r.select(period=4)
        r_da.append(abs(pearson(r.Kd, r.Da)))
        r_dv.append(abs(pearson(r.Kd, r.Dv)))
    pos = [k for k, v in enumerate(values) if v > 0]
    k = min(pos, key=lambda j: r_da[j])
    least = float(values[k])
    if pos[0] < k < pos[-1]:
        x = np.log10([values[k - 1], values[k], values[k + 1]])
        y = np.array(r_da[k - 1:k + 2])
        den = (x[0] - 2 * x[1] + x[2])
        if den != 0 and (y[0] - 2 * y[1] + y[2]) > 0:
            # vertex of the parabola through three points (non-uniform spacing)
            c = np.polyfit(x, y, 2)
            least = float(10 ** (-c[1] / (2 * c[0])))
    return {"C_s": [float(v) for v in values], "r_Kd_Da": r_da, "r_Kd_Dv": r_dv,
            "least": least, "estimate": float(damping_impedance(p))}


def measure_all():
    """Every measure of docs/paper.md, as a dict of plain numbers (takes a few seconds)."""
    m = {}
    # Figs. 2-4: the steady runs
    for name in ("fig2", "fig3", "fig4"):
        r = simulate(preset(name), "steady")
        m[f"{name}.N"] = float(r.meta["N"])
        m[f"{name}.Kd_min"], m[f"{name}.Kd_max"] = float(r.Kd.min()), float(r.Kd.max())
        m[f"{name}.contact_lost_fraction"] = float(np.mean(r.Kd == 0.0))
        f, amp = line_spectrum(r, "Kd")
        band = f > 1.5 * r.meta["f_mesh"]
        m[f"{name}.Kd_strongest_above_mesh_hz"] = float(f[band][np.argmax(amp[band])])
    # Figs. 9-11: the run-up
    for name in ("fig9", "fig10", "fig11"):
        r = simulate(preset(name), "full")
        p1 = r.select(period=1)
        m[f"{name}.period1_Kd_min"] = float(np.nanmin(p1.Kd))
        m[f"{name}.period1_Kd_max"] = float(np.nanmax(p1.Kd))
        m[f"{name}.runup_swing_hz"], m[f"{name}.runup_swing_rms"] = runup_swing(r)
    # a, b: likeness of K_d, Δa and Δv in period 4
    for name in ("fig9", "fig10"):
        r = simulate(preset(name), "full").select(period=4)
        m[f"{name}.r_Kd_Da"] = pearson(r.Kd, r.Da)
        m[f"{name}.r_Kd_Dv"] = pearson(r.Kd, r.Dv)
    for label, kw in (("no_mesh_damping", {"C_h": 0.0}), ("no_friction", {"mu": 0.0}),
                      ("neither", {"C_h": 0.0, "mu": 0.0})):
        r = simulate(preset("fig10"), "steady", **kw)
        m[f"a.{label}.r_Kd_Da"] = pearson(r.Kd, r.Da)
    # c: impulse onsets
    for a in (0.5, 0.1):
        kw = dict(IMPULSE_RUN, a_e=a)
        on = impulse_onsets(simulate(None, "steady", **kw), simulate(None, "steady", e1_um=0.0, **kw))
        m[f"c.a={a}.onsets_median"] = [float(v) for v in np.median(on, axis=0)]
        m[f"c.a={a}.onsets_max_error"] = float(max(np.max(np.abs(on[:, 0])), np.max(np.abs(on[:, 1] - a))))
        w, wo = (simulate(preset("fig10"), "steady", **kw),
                 simulate(preset("fig10"), "steady", e1_um=0.0, **kw))
        for s in ("Kd", "Da", "Dv"):
            m[f"c.a={a}.clarity_{s}"] = impulse_clarity(w, wo, s, a)
    # d, e: local faults
    healthy = simulate(None, "steady")
    m["healthy.fidelity_Kd1"] = fault_fidelity(healthy, "Kd1", "Kd")
    m["healthy.fidelity_Ad"] = fault_fidelity(healthy, "Ad", "Da")
    for name in ("fig13", "fig14", "fig15", "fig16", "fig17"):
        r = simulate(preset(name), "steady")
        ref = simulate(preset(name, faults=[]), "steady")  # the same C_s and fixed A
        for s in ("Kd", "Da", "Kd1", "Ad"):
            m[f"{name}.{s}.peak_deviation"] = float(tooth_map(r, ref, s)[0].max())
            m[f"{name}.{s}.extent"] = fault_extent(r, ref, s)
        m[f"{name}.fidelity_Kd1"] = fault_fidelity(r, "Kd1", "Kd")
        m[f"{name}.fidelity_Ad"] = fault_fidelity(r, "Ad", "Da")
    # f: tooth-to-tooth spread against r
    for rv in (0.0, 0.1, 0.3, 1.0):
        r = simulate(preset("fig12"), "steady", r=rv)
        for s in ("Ad", "Da", "Kd"):
            m[f"f.r={rv}.spread_{s}"] = tooth_spread(r, s)
    # g: period 1 spectra (and two stiffnesses that move f_n)
    for name, kw in (("fig9", {}), ("fig10", {}), ("fig9.C=1e9", {"C": 1e9}),
                     ("fig9.C=3e9", {"C": 3e9})):
        r = simulate(preset(name.split(".")[0]), "full", **kw)
        for s in ("Kd", "Da"):
            for k, v in mesh_and_natural_peaks(r, s).items():
                m[f"g.{name}.{s}.{k}"] = v
    # h: peak K_d against e
    for label, (vals, peaks) in peak_sweep().items():
        m[f"h.{label}"] = dict(zip([float(v) for v in vals], [float(p) for p in peaks]))
    return m
