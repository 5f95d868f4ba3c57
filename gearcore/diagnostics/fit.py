"""Which fault on which pinion tooth explains a measured synchronous average.

The model gives the circumference acceleration difference Da of a gearbox in
a chosen condition; a sensor on the housing sees Da after an unknown transfer
path H, plus what the average has not removed.  In the order domain of one
pinion revolution (order n = n-th harmonic of the pinion speed f1),

    Y(n) = H(n f1) * Da_c(n) + E(n),     E(n) ~ complex normal, variance v(n),

with v(n) the variance of the average's order n estimated from the spread of
the revolutions (`gearcore.diagnostics.measurement.analyse`).

The path
--------
H is estimated at the mesh harmonics n = j*z1, where every condition has
strong content, and interpolated between them (log amplitude and unwrapped
phase linear in n): the path is taken as smooth over one mesh-frequency step.

- With a baseline record B of the same gearbox in good condition (same path):
  H_j = B(j z1)/Da_0(j z1) with the model's healthy run Da_0, and a candidate c
  predicts Y_c = B + H*(Da_c - Da_0).  Whatever of the gearbox's own healthy
  signature the model misses cancels with B.
- Without a baseline: H_j = Y(j z1)/Da_c(j z1) from the measurement itself,
  and Y_c = H*Da_c.  A fault changes the mesh harmonics a little, so this
  estimate depends on the candidate; the result is less certain (it also
  relies on the model's healthy sidebands being right).

The test
--------
Over the orders U that carry the fault's sidebands (4 .. n_max except the mesh
harmonics, which the path estimate uses), T_c = sum 2|Y - Y_c|^2/v is
chi-square with 2|U| degrees of freedom when c is the truth.  The healthy
condition's T_0 against the best fault's T_c gives the likelihood-ratio
statistic Lambda = T_0 - T_c.  When the gearbox is healthy, each
(family, tooth) candidate with its one fitted severity has Lambda ~ chi2(1)
(approximately); over C = 2*z1 candidates the Bonferroni bound gives
``P(max Lambda > chi2.isf(alpha/C, 1)) <= alpha``.  So: a fault is declared
only when its Lambda passes that level, and the false-alarm rate per record
is at most `alpha` (default 0.001).

The search
----------
Families: "cracked" (stiffness factor f, 0 <= f < 1; f = 0 is "broken") and
"pitted" (depth d over the single-contact zone [b_k, c_k] of the tooth's mesh
period).  (1) Every tooth with a coarse grid of severities is solved; (2) the
best tooth of each family is solved again on a fine severity scan (the
response changes fast at low stiffness factors, where the teeth begin to
separate, so a coarse grid alone can miss the right basin); (3) the severity
is refined by least squares (`scipy.optimize.least_squares`) between the
scan's neighbours of its best, with its standard deviation from the Jacobian.
The solver jobs of every stage run through one ``map`` given by the caller (a
process pool in the command line, the dashboard's workers).  Cracked against
broken: broken is reported when f = 0 fits within the 95 % likelihood-ratio
interval of the fitted f.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np
from scipy.optimize import least_squares
from scipy.stats import chi2 as chi2_dist

from ..model.params import GearboxParams
from ..model.simulate import derived, simulate
from .measurement import Record, analyse, load_measurement
from .signals import shaft_angle
from .tsa import synchronous_average

__all__ = [
    "CRACK_FACTORS", "PIT_DEPTHS_UM", "DEFAULT_ALPHA", "FitError", "candidate_faults", "fault_list",
    "model_spectrum", "model_spectra", "Comparison", "FitResult", "fit", "fit_record",
    "MODEL_REVOLUTIONS", "CRACK_SCAN", "PIT_SCAN_UM", "refine_severity", "grid_jobs", "check_params",
    "model_speed_rpm",
]

#: Stiffness factors solved on the coarse grid, every tooth (0: broken). [-]
CRACK_FACTORS = (0.0, 0.15, 0.3, 0.45, 0.6, 0.75, 0.9)
#: Pit depths solved on the coarse grid, every tooth. [um]
PIT_DEPTHS_UM = (2.0, 5.0, 12.0, 30.0)
#: Stiffness factors of the fine scan of the best tooth (the response changes fast at low
#: factors, where the teeth start to separate). [-]
CRACK_SCAN = tuple(round(0.02 * i, 2) for i in range(50))
#: Pit depths of the fine scan of the best tooth. [um]
PIT_SCAN_UM = tuple(float(round(v, 3)) for v in np.geomspace(0.5, 100.0, 24))
#: False-alarm rate per record of the healthy verdict's test. [-]
DEFAULT_ALPHA = 1e-3
#: Revolutions of the model's steady run averaged (after settling). [-]
MODEL_REVOLUTIONS = 2
#: A mesh harmonic sets the path only while its power is this many times the noise's. [-]
HARMONIC_SNR = 25.0
FAMILIES = ("cracked", "pitted")


class FitError(ValueError):
    """A gearbox file or option the fit cannot use (exit code 2)."""


def fault_list(family, tooth, severity, params):
    """The `faults` entry of one candidate (docs/model.md 8)."""
    tooth = int(tooth)
    if family == "healthy":
        return []
    if family == "cracked":
        f = float(severity)
        if f <= 0.0:
            return [{"kind": "broken", "tooth": tooth}]
        return [{"kind": "stiffness", "tooth": tooth, "factor": min(f, 1.0)}]
    if family == "pitted":
        return [{"kind": "pitting", "tooth": tooth, "depth_um": float(severity),
                 "start": float(params["b_k"]), "end": float(params["c_k"])}]
    raise ValueError(f"Unknown fault family {family!r}; allowed: healthy, {', '.join(FAMILIES)}.")


def candidate_faults(z1):
    """The grid: (family, tooth, severity) for every tooth, family and grid severity."""
    out = [("healthy", 0, 0.0)]
    for k in range(int(z1)):
        out += [("cracked", k, f) for f in CRACK_FACTORS]
        out += [("pitted", k, d) for d in PIT_DEPTHS_UM]
    return out


def _model_params(params, faults, revolutions):
    z1 = int(params["z1"])
    return {**params, "faults": faults, "show_mesh": (revolutions + 1) * z1 + 2,
            "settle_mesh": max(int(params["settle_mesh"]), 2 * z1)}


def model_spectrum(params, faults, n_orders, revolutions=MODEL_REVOLUTIONS, max_seconds=60.0):
    """Complex order amplitudes 0..n_orders of the model's Da averaged on the pinion. [m/s^2]

    A steady run (`gearcore.simulate`) records `revolutions` + 1 revolutions
    after at least two revolutions of settling; the revolution marks come from
    the pinion angle itself (phi2 = 2*pi*k: tooth 0 enters mesh) and the
    average is `gearcore.diagnostics.tsa.synchronous_average` on them.  Raises
    `gearcore.model.simulate.SimulationError` if the solver stops.
    """

    p = _model_params(params, faults, revolutions)
    r = simulate(p, "steady", max_seconds=max_seconds)
    phi = shaft_angle(r, "pinion")
    k = np.arange(math.ceil(phi[0] / (2 * math.pi)), math.floor(phi[-1] / (2 * math.pi)) + 1)
    pulses = np.interp(2 * math.pi * k, phi, r.t)
    M = int(p["z1"]) * int(p["samples_per_mesh"])
    _, mean, _ = synchronous_average(r.t, r.Da, pulses, samples_per_rev=M)
    X = np.fft.rfft(mean) / M
    if n_orders + 1 > X.size:
        X = np.concatenate([X, np.zeros(n_orders + 1 - X.size, complex)])
    return X[:n_orders + 1]


def model_spectra(params, candidates, n_orders, max_seconds=60.0):
    """`model_spectrum` of each (family, tooth, severity): a worker's job (no panel import)."""
    return [model_spectrum(params, fault_list(f, k, s, params), n_orders, max_seconds=max_seconds)
            for f, k, s in candidates]


# ---------------------------------------------------------------------------
# Comparing a candidate with the measurement through the estimated path
# ---------------------------------------------------------------------------

def _path(num, den, harm, n):
    """H over orders 0..n from H_j = num_j/den_j at the harmonic orders `harm`."""
    H = num / np.where(den != 0, den, 1e-300)
    amp = np.log(np.abs(H) + 1e-300)
    ph = np.unwrap(np.angle(H))
    orders = np.arange(n + 1)
    la = np.interp(orders, harm, amp)
    p = np.interp(orders, harm, ph)
    if harm.size >= 2:
        lo, hi = orders < harm[0], orders > harm[-1]
        p[lo] = ph[0] + (ph[1] - ph[0]) / (harm[1] - harm[0]) * (orders[lo] - harm[0])
        p[hi] = ph[-1] + (ph[-1] - ph[-2]) / (harm[-1] - harm[-2]) * (orders[hi] - harm[-1])
    return np.exp(la + 1j * p)


@dataclass
class Comparison:
    """A measured average (and baseline) set up for comparing candidates.

    Attributes
    ----------
    Y : ndarray
        Measured order amplitudes 0..n_max. [m/s^2]
    v : ndarray
        Noise variance of Y - prediction per order. [(m/s^2)^2]
    M0 : ndarray
        The model's healthy order amplitudes. [m/s^2]
    z1 : int
    harm : ndarray
        Mesh harmonic orders that set the path.
    used : ndarray
        Orders compared (the sidebands' orders). [-]
    B : ndarray or None
        Baseline order amplitudes. [m/s^2]
    """

    Y: np.ndarray
    v: np.ndarray
    M0: np.ndarray
    z1: int
    harm: np.ndarray
    used: np.ndarray
    B: np.ndarray | None = None
    H_B: np.ndarray | None = None

    @property
    def n_max(self):
        return self.Y.size - 1

    @classmethod
    def build(cls, measured, model_healthy, baseline=None):
        """From `MeasuredAverage` objects and the healthy model's spectrum."""
        z1 = measured.z1
        n_avail = min(measured.spectrum.size, model_healthy.size) - 1
        if baseline is not None:
            n_avail = min(n_avail, baseline.spectrum.size - 1)
        n_avail = int(0.9 * n_avail)
        ref = measured if baseline is None else baseline
        js = np.arange(1, n_avail // z1 + 1)
        strong = np.abs(ref.spectrum[js * z1]) ** 2 > HARMONIC_SNR * ref.noise_var[js * z1]
        if strong.sum() < 2:
            raise FitError("the measured average shows fewer than 2 mesh harmonics above the noise; "
                           "check the accel channel, --rpm or the tach, and that the gearbox file "
                           "matches the measured gearbox (z1).")
        harm = js[strong] * z1  # the harmonics that set the path (weak ones are interpolated over)
        n_max = min(int(harm[-1] + 0.5 * z1), n_avail)
        orders = np.arange(n_max + 1)
        used = orders[(orders >= 4) & (orders % z1 != 0)]
        Y = measured.spectrum[:n_max + 1]
        v = measured.noise_var[:n_max + 1].copy()
        M0 = model_healthy[:n_max + 1]
        B = H_B = None
        if baseline is not None:
            B = baseline.spectrum[:n_max + 1]
            v = v + baseline.noise_var[:n_max + 1]
            H_B = _path(B[harm], M0[harm], harm, n_max)
        return cls(Y=Y, v=v, M0=M0, z1=z1, harm=harm, used=used, B=B, H_B=H_B)

    def predict(self, Mc):
        """The candidate's average as the sensor would see it. [m/s^2]"""
        Mc = Mc[:self.n_max + 1]
        if self.B is not None:
            return self.B + self.H_B * (Mc - self.M0)
        return _path(self.Y[self.harm], Mc[self.harm], self.harm, self.n_max) * Mc

    def whitened(self, Mc):
        """Real residual vector whose sum of squares is T_c (chi-square, 2|U| dof)."""
        r = (self.Y - self.predict(Mc))[self.used]
        w = np.sqrt(2.0 / self.v[self.used])
        return np.concatenate([r.real * w, r.imag * w])

    def chi2(self, Mc):
        """T_c = sum over the used orders of 2|Y - Y_c|^2/v. [-]"""
        r = self.whitened(Mc)
        return float(r @ r)

    @property
    def dof(self):
        return 2 * int(self.used.size)


# ---------------------------------------------------------------------------
# The search
# ---------------------------------------------------------------------------

@dataclass
class FitResult:
    """What `fit` found (its `to_json` is the command line's --json object)."""

    verdict: str
    tooth: int | None
    estimates: dict
    uncertainty: dict
    ranking: list
    revolutions: int
    speed_rpm: float
    details: dict = field(default_factory=dict)

    def to_json(self):
        return {"verdict": self.verdict, "tooth": self.tooth, "estimates": self.estimates,
                "uncertainty": self.uncertainty, "ranking": self.ranking,
                "revolutions": self.revolutions, "speed_rpm": self.speed_rpm}


def _serial_map(fn, jobs):
    return [fn(*job) for job in jobs]


def _chunks(items, n):
    n = max(1, int(n))
    size = max(1, math.ceil(len(items) / n))
    return [items[i:i + size] for i in range(0, len(items), size)]


def grid_jobs(params, n_orders, chunks=8, max_seconds=60.0):
    """The grid's candidates and the worker jobs (args of `model_spectra`) that solve them."""
    cands = candidate_faults(params["z1"])
    return cands, [(params, c, n_orders, max_seconds) for c in _chunks(cands, chunks)]


def _run(map_fn, params, cands, n_orders, chunks, max_seconds, progress, stage, done0, total):
    """Spectra of `cands`, solved through `map_fn` in `chunks` jobs; progress counted on."""
    out = []
    jobs = [(params, c, n_orders, max_seconds) for c in _chunks(cands, chunks)]
    for spectra in map_fn(model_spectra, jobs):
        out.extend(spectra)
        progress(stage, done0 + len(out), total)
    return out


def refine_severity(comparison, params, family, tooth, start, lo, hi, max_seconds=60.0):
    """Least-squares severity of one (family, tooth) inside [lo, hi]: a worker's job.

    `scipy.optimize.least_squares` on the whitened residual (`Comparison.whitened`),
    its sum of squares being T; the standard deviation comes from the
    Jacobian, widened by sqrt(T/dof) where the residual left exceeds the noise.

    Returns
    -------
    dict
        severity, sd, T, nfev.
    """

    n = comparison.n_max
    cache = {}

    def spectrum(sev):
        key = round(float(sev), 6)
        if key not in cache:
            cache[key] = model_spectrum(params, fault_list(family, tooth, key, params), n,
                                        max_seconds=max_seconds)
        return cache[key]

    x0 = float(np.clip(start, lo + 1e-3 * (hi - lo), hi - 1e-3 * (hi - lo)))
    width = hi - lo
    sol = least_squares(lambda x: comparison.whitened(spectrum(x[0])), [x0], bounds=([lo], [hi]),
                        diff_step=0.05 * width / max(abs(x0), 1e-6), x_scale=[width],
                        xtol=1e-3, max_nfev=10)
    sev = float(sol.x[0])
    T = float(2 * sol.cost)
    J = sol.jac
    info = float((J.T @ J).ravel()[0]) if J.size else 0.0
    sd = math.sqrt(1.0 / info) if info > 0 else math.inf
    sd *= math.sqrt(max(1.0, T / comparison.dof))
    return {"severity": sev, "sd": sd, "T": T, "nfev": int(sol.nfev)}


def model_speed_rpm(params):
    """The model's steady operating speed of the pinion (docs/model.md 10). [rpm]"""

    return float(derived(SimpleNamespace(**params))["n_op_rpm"])


def check_params(params):
    """The gearbox as a plain dict, without faults; FitError on a gearbox that has faults."""

    if isinstance(params, GearboxParams):
        d = params.to_dict()
    else:
        d = GearboxParams.from_dict(dict(params)).to_dict()
    if d.get("faults"):
        raise FitError("the gearbox file holds 'faults'; give the known design without faults "
                       "(the fit searches for them).")
    return d


def _scan_values(family):
    return CRACK_SCAN if family == "cracked" else PIT_SCAN_UM


def fit_record(measured, params, baseline=None, *, alpha=DEFAULT_ALPHA, map_fn=None, progress=None,
               max_seconds=60.0, chunks=8, spectra=None):
    """Fit a `MeasuredAverage` (and a baseline one): the condition that explains it.

    Stages (see the module notes): (1) every tooth of both families on the
    coarse grid; (2) the best tooth of each family on a fine severity scan;
    (3) least-squares refinement around the scan's best; then the test.

    Parameters
    ----------
    measured, baseline : gearcore.diagnostics.measurement.MeasuredAverage
    params : GearboxParams or dict
        Known design and operation, without faults.
    alpha : float
        False-alarm rate per record of the healthy verdict. [-]
    map_fn : callable(fn, list of args tuples) -> iterable of results in order, optional
        Runs the solver jobs (e.g. on a process pool); default in this process.
    progress : callable(stage, done, total), optional
    spectra : list of ndarray, optional
        The coarse grid's model spectra (`model_spectra` over `grid_jobs`) when
        already solved for this gearbox and record length (they do not depend
        on the record's noise).

    Returns
    -------
    FitResult
    """

    if not (isinstance(alpha, float) and 0 < alpha < 0.5):
        raise FitError(f"--alpha = {alpha!r}; allowed: 0 < alpha < 0.5.")
    p = check_params(params)
    z1 = int(p["z1"])
    if z1 != measured.z1:
        raise FitError(f"the average was taken for z1 = {measured.z1}, the gearbox has {z1}.")
    map_fn = _serial_map if map_fn is None else map_fn
    progress = progress or (lambda *a: None)
    n_orders = measured.spectrum.size - 1
    grid = candidate_faults(z1)
    n_scan = sum(len(_scan_values(f)) for f in FAMILIES)
    total = len(grid) + n_scan + len(FAMILIES)
    if spectra is None:
        progress("solving", 0, total)
        spectra = _run(map_fn, p, grid, n_orders, chunks, max_seconds, progress, "solving", 0, total)
    elif len(spectra) != len(grid):
        raise FitError(f"{len(spectra)} spectra given for {len(grid)} candidates.")
    comp = Comparison.build(measured, spectra[0], baseline)
    T = np.array([comp.chi2(sp) for sp in spectra])
    T0 = float(T[0])
    best = {}  # (family, tooth) -> (severity, T, sd)
    for (fam, k, sev), t in zip(grid, T):
        if fam != "healthy" and ((fam, k) not in best or t < best[(fam, k)][1]):
            best[(fam, k)] = (sev, float(t), math.nan)
    # (2) the fine scan of each family's best tooth
    tops = {fam: min((k for (f, k) in best if f == fam), key=lambda k: best[(fam, k)][1])
            for fam in FAMILIES}
    scan = [(fam, tops[fam], float(v)) for fam in FAMILIES for v in _scan_values(fam)]
    done = len(grid)
    scan_spectra = _run(map_fn, p, scan, n_orders, chunks, max_seconds, progress, "scanning", done, total)
    done += len(scan)
    for (fam, k, sev), sp in zip(scan, scan_spectra):
        t = comp.chi2(sp)
        if t < best[(fam, k)][1]:
            best[(fam, k)] = (sev, t, math.nan)
    # (3) least squares between the scan's neighbours of the best
    jobs = []
    for fam in FAMILIES:
        k = tops[fam]
        vals = np.asarray(_scan_values(fam), dtype=float)
        sev = best[(fam, k)][0]
        i = int(np.argmin(np.abs(vals - sev)))
        lo = vals[max(i - 1, 0)]
        hi = vals[min(i + 1, vals.size - 1)]
        if fam == "cracked":
            hi = 0.999 if i == vals.size - 1 else hi  # up to (almost) healthy
        jobs.append((comp, p, fam, k, sev, float(lo), float(hi), max_seconds))
    refined = {}
    for fam, r in zip(FAMILIES, map_fn(refine_severity, jobs)):
        refined[fam] = r
        done += 1
        progress("refining", done, total)
        k = tops[fam]
        sev, t, _ = best[(fam, k)]
        best[(fam, k)] = (r["severity"], r["T"], r["sd"]) if r["T"] <= t else (sev, t, r["sd"])
    # the test and the verdict
    C = len(FAMILIES) * z1
    threshold = float(chi2_dist.isf(alpha / C, 1))
    ranking = []
    for (fam, k), (sev, t, sd) in best.items():
        kind = "broken" if fam == "cracked" and sev <= 0 else fam
        ranking.append({"kind": kind, "tooth": int(k), "score": T0 - t, "severity": float(sev),
                        "sd": sd, "family": fam, "T": t})
    ranking.sort(key=lambda r: -r["score"])
    top = ranking[0]
    lam = float(top["score"])
    unc = {"alpha": alpha,
           "test": f"likelihood ratio of the best fault against healthy, Bonferroni over {C} "
                   "(family, tooth) candidates",
           "lr_statistic": lam, "threshold": threshold,
           "p_value": float(min(1.0, C * chi2_dist.sf(max(lam, 0.0), 1))),
           "chi2_healthy": T0, "dof": comp.dof,
           "path": "baseline" if comp.B is not None else "estimated from the measurement",
           "certainty": "higher (baseline: the path and the gearbox's own signature cancel)"
           if comp.B is not None else
           "lower (no baseline: the path is estimated from the measurement and the model)"}
    verdict, tooth, est = "healthy", None, {}
    if lam > threshold:
        tooth = top["tooth"]
        unc["chi2_fault"] = top["T"]
        if top["family"] == "cracked":
            # broken when f = 0 lies inside the 95 % likelihood-ratio interval of the factor
            t_broken = min(t for (fam, k, sev), t in zip(grid, T) if fam == "cracked" and
                           k == tooth and sev == 0.0)
            unc["factor_sd"] = float(top["sd"])
            if top["severity"] <= 0 or t_broken - top["T"] <= chi2_dist.isf(0.05, 1):
                verdict = "broken"
            else:
                verdict, est = "cracked", {"factor": top["severity"]}
        else:
            verdict, est = "pitted", {"depth_um": top["severity"]}
            unc["depth_um_sd"] = float(top["sd"])
    unc["noise_rms_m_s2"] = measured.noise_rms
    unc["tach_offset_teeth"] = measured.tach_offset_teeth
    unc["model_speed_rpm"] = model_speed_rpm(p)
    return FitResult(verdict=verdict, tooth=tooth, estimates=est, uncertainty=unc,
                     ranking=[{"kind": r["kind"], "tooth": r["tooth"], "score": float(r["score"])}
                              for r in ranking],
                     revolutions=measured.revolutions, speed_rpm=float(measured.speed_rpm),
                     details={"T0": T0, "refined": refined, "grid_T": T, "comparison": comp,
                              "best": ranking[0]})


def fit(measurement, params, baseline=None, *, channels=None, scale=1.0, rpm=None, pulses_per_rev=1,
        tach_offset_teeth=0.0, fs=None, alpha=DEFAULT_ALPHA, map_fn=None, progress=None,
        max_seconds=60.0):
    """`fit_record` from files (or `Record` objects): read, average, fit.

    Raises `gearcore.diagnostics.measurement.MeasurementError` / `FitError` on bad input and
    `gearcore.model.simulate.SimulationError` if the solver fails.
    """

    p = check_params(params)
    z1 = int(p["z1"])

    def average_of(m):
        rec = m if isinstance(m, Record) else load_measurement(
            m, channels=channels, scale=scale, rpm=rpm, pulses_per_rev=pulses_per_rev, fs=fs)
        return analyse(rec, z1, tach_offset_teeth)

    measured = average_of(measurement)
    base = None if baseline is None else average_of(baseline)
    return fit_record(measured, p, base, alpha=alpha, map_fn=map_fn, progress=progress,
                      max_seconds=max_seconds)
