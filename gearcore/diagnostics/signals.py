"""A measured-like housing signal and a once-per-revolution tachometer.

The model's outputs are what an ideal synchronous summation would give.  A
sensor on the gearbox housing sees something else: the mesh excitation after
the housing's own dynamics, mixed with vibration from other shafts and random
sources, plus sensor noise.  This module builds such a signal from a `Result`,
reproducibly from one seed, together with a tachometer made from the simulated
shaft angle, so that `gearcore.diagnostics.tsa` can do what a diagnostic system does.

Signal model (docs/diagnostics.md, "The measured-like signal")::

    a_h(t) = s(t) + o(t) + q(t) + n(t)

    s = H_housing[Da]                         synchronous gear part
    o = sum_j A_j * rms(s) * cos(2*pi*k_j*f_1*t + phi_j)
                                              another shaft's orders k_j (non-integer
                                              orders of the pinion speed f_1)
    q = H_housing[white noise], rms(q) = random_level * rms(s)
                                              random, structure-borne vibration
    n = white noise, var(n) = var(s) / 10**(snr_db/10)
                                              sensor noise at the chosen SNR

H_housing is one damped housing resonance (`housing_response`).  Phases
phi_j, the random part and the noise are drawn from
``numpy.random.SeedSequence(seed)``: one child sequence each, so changing one
level never changes the others' draws.

Shaft angles
------------
The simulation does not return the pinion angle, but it does return the mesh
position: ``tooth + tau`` is phi2*z1/(2*pi) modulo z1 (docs/model.md 3; tooth 0 enters
mesh at phi2 = 0).  `shaft_angle` unwraps it sample by sample (it advances by
about 1/samples_per_mesh per sample, far below half a revolution) and adds the
whole revolutions completed before the first recorded sample, estimated from
the nominal mesh period as round((t0/T - pom0)/z1).  The pinion angle is then
exact to rounding.  The wheel angle is taken as phi2/u: the elastic mesh
deflection x/r2 (micrometres over the base radius, below 1e-4 rad) is left
out, which moves a tachometer edge by less than a hundredth of a degree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy import signal as _sig

__all__ = [
    "SHAFTS", "Housing", "Measurement", "shaft_angle", "shaft_teeth", "housing_response",
    "housing_filter",
    "tachometer", "pulse_times", "measure", "DEFAULT_TONES",
]

#: The shafts a tachometer can sit on and a synchronous average can follow.
SHAFTS = ("pinion", "wheel")

#: Default non-synchronous tones: a second machine shaft turning at 1.37 times
#: the pinion speed, its first two orders, amplitudes relative to rms(s).
DEFAULT_TONES = ((1.37, 0.3), (2.74, 0.15))


@dataclass(frozen=True)
class Housing:
    """One damped housing resonance between the mesh and the sensor.

    Attributes
    ----------
    f_h : float
        Natural frequency of the housing mode. [Hz]
    zeta : float
        Damping ratio of the housing mode. [-]
    gain : float
        Housing acceleration per unit of Da well below f_h. [-]
    """

    f_h: float = 4000.0
    zeta: float = 0.05
    gain: float = 1.0

    def __post_init__(self):
        if not (math.isfinite(self.f_h) and self.f_h > 0):
            raise ValueError(f"Parameter 'f_h' = {self.f_h!r}; allowed: a positive frequency [Hz].")
        if not (math.isfinite(self.zeta) and 0 < self.zeta < 1):
            raise ValueError(f"Parameter 'zeta' = {self.zeta!r}; allowed: 0 < zeta < 1.")
        if not (math.isfinite(self.gain) and self.gain > 0):
            raise ValueError(f"Parameter 'gain' = {self.gain!r}; allowed: gain > 0.")


def housing_response(x, fs, f_h=4000.0, zeta=0.05, gain=1.0):
    """Pass a signal through one damped housing resonance.

    Parameters
    ----------
    x : array_like
        Excitation sampled uniformly (here Da). [m/s^2]
    fs : float
        Sampling rate. [Hz]
    f_h : float
        Natural frequency of the housing mode; must lie below fs/2. [Hz]
    zeta : float
        Damping ratio. [-]
    gain : float
        Static gain (response per unit input far below f_h). [-]

    Returns
    -------
    ndarray
        Housing acceleration on the same samples. [m/s^2]

    Notes
    -----
    The continuous transfer function is that of a single mode driven by a
    force proportional to the input,

        H(s) = gain * w_h^2 / (s^2 + 2*zeta*w_h*s + w_h^2),   w_h = 2*pi*f_h,

    so the response equals ``gain*x`` at low frequency, is ``gain/(2*zeta)``
    times the input at f_h (lagging by 90 degrees), and falls as (f_h/f)^2
    above it.  It is discretised by the bilinear transform with the frequency
    pre-warped at f_h, so the peak sits exactly at f_h.  The filter starts in
    the steady state of a constant input equal to the first sample, so a
    transient of a few 1/(zeta*w_h) seconds remains at the start.
    """
    x = np.asarray(x, dtype=float)
    if not (0 < f_h < fs / 2):
        raise ValueError(f"Parameter 'f_h' = {f_h!r} Hz; allowed: 0 < f_h < fs/2 = {fs / 2:g} Hz.")
    b, a, zi = _housing_coefficients(fs, f_h, zeta)
    y, _ = _sig.lfilter(b, a, x, zi=zi * (x[0] if x.size else 0.0))
    return gain * y


@lru_cache(maxsize=64)
def _housing_coefficients(fs, f_h, zeta):
    # (b, a) and the unit-step initial state: the same for every run at one speed
    b, a = housing_filter(fs, f_h, zeta)
    zi = _sig.lfilter_zi(b, a)
    for v in (b, a, zi):
        v.flags.writeable = False
    return b, a, zi


def housing_filter(fs, f_h, zeta):
    """Coefficients (b, a) of the discrete housing resonance of `housing_response`.

    The bilinear transform s = K (1 - 1/z)/(1 + 1/z), K = 2*fs, of
    w^2/(s^2 + 2*zeta*w*s + w^2) with w pre-warped to 2*fs*tan(pi*f_h/fs).
    """
    w = 2 * fs * math.tan(math.pi * f_h / fs)
    K = 2 * fs
    a0 = K * K + 2 * zeta * w * K + w * w
    b = np.array([w * w, 2 * w * w, w * w]) / a0
    a = np.array([1.0, (2 * w * w - 2 * K * K) / a0, (K * K - 2 * zeta * w * K + w * w) / a0])
    return b, a


def shaft_teeth(params, shaft):
    """Teeth of `shaft` ("pinion": z1, "wheel": z2). [-]"""
    _check_shaft(shaft)
    return params.z1 if shaft == "pinion" else params.z2


def _check_shaft(shaft):
    if shaft not in SHAFTS:
        raise ValueError(f"Unknown shaft {shaft!r}; allowed: {', '.join(SHAFTS)}.")


def shaft_angle(result, shaft="pinion"):
    """Unwrapped angle of the pinion or the wheel at every sample. [rad]

    Parameters
    ----------
    result : gearcore.Result
        A simulation result (steady, or full from its start).
    shaft : {"pinion", "wheel"}

    Returns
    -------
    ndarray
        phi2 (pinion) or phi2/u (wheel), continuous. [rad]

    Notes
    -----
    pom = phi2*z1/(2*pi) is rebuilt from the mesh position: ``tooth + tau``
    gives pom modulo z1, its sample-to-sample steps are taken modulo z1 into
    (-z1/2, z1/2], and the whole revolutions before the first sample come from
    the nominal mesh period T (see the module notes).
    """
    _check_shaft(shaft)
    z1 = result.param_value("z1")
    pos = result.tooth.astype(float) + result.tau
    if pos.size == 0:
        return pos
    step = _mod_near(np.diff(pos) + z1 / 2, z1) - z1 / 2
    pom = np.concatenate([[pos[0]], pos[0] + np.cumsum(step)])
    pom += z1 * round((result.t[0] / result.meta["T"] - pos[0]) / z1)
    phi2 = 2 * math.pi * pom / z1
    return phi2 if shaft == "pinion" else phi2 / result.meta["u"]


def _mod_near(v, m):
    """``numpy.mod(v, m)`` for m > 0, cheaply where -m < v < 2m (the unwrap's case).

    There the remainder is v, v + m or v - m, the same floating-point result as
    numpy's fmod-based one (v - m is exact for m <= v < 2m; a zero may differ in
    sign only); other values go through numpy.mod.
    """
    out = np.where(v < 0.0, v + m, np.where(v >= m, v - m, v))
    far = (v <= -m) | (v >= 2 * m)
    if far.any():
        out[far] = np.mod(v[far], m)
    return out


def tachometer(t, angle, edge_deg=None, width_deg=30.0, high=5.0):
    """A once-per-revolution pulse train from a shaft angle. [V]

    Parameters
    ----------
    t : array_like
        Sample times, uniform. [s]
    angle : array_like
        Unwrapped shaft angle at each sample. [rad]
    edge_deg : float, optional
        Angle over which each edge rises or falls.  Default: four samples'
        worth at the mean speed, so that an edge is always resolved. [deg]
    width_deg : float
        Angular width of the pulse (mid-rise to mid-fall). [deg]
    high : float
        Pulse height. [V]

    Returns
    -------
    ndarray
        Tachometer voltage: rising through high/2 exactly where the angle
        passes a whole number of revolutions. [V]
    """
    t = np.asarray(t, dtype=float)
    angle = np.asarray(angle, dtype=float)
    if edge_deg is None:
        speed = abs(angle[-1] - angle[0]) / max(t[-1] - t[0], 1e-300)
        edge_deg = math.degrees(4 * speed * (t[1] - t[0])) if t.size > 1 else 1.0
    e = math.radians(edge_deg)
    w = math.radians(width_deg)
    if not (0 < e < w < 2 * math.pi - e):
        raise ValueError(f"Parameter 'width_deg' = {width_deg!r}; allowed: edge_deg < width_deg < "
                         f"360 - edge_deg (edge_deg = {edge_deg:.4g}).")
    # angle measured from half an edge before the revolution mark
    a = angle + e / 2
    # numpy.mod, or for a non-negative angle (as recorded runs have) the same from fmod alone
    a = np.fmod(a, 2 * math.pi) if a.size and a.min() >= 0 else np.mod(a, 2 * math.pi)
    rise = np.clip(a / e, 0.0, 1.0)
    fall = np.clip((w + e - a) / e, 0.0, 1.0)
    return high * np.minimum(rise, fall)


def pulse_times(t, v, threshold=None):
    """Times where a tachometer voltage rises through its threshold. [s]

    Parameters
    ----------
    t : array_like
        Sample times. [s]
    v : array_like
        Tachometer voltage. [V]
    threshold : float, optional
        Default: halfway between the smallest and largest voltage. [V]

    Returns
    -------
    ndarray
        Crossing times, found by linear interpolation between the two samples
        that bracket each rising crossing. [s]
    """
    t = np.asarray(t, dtype=float)
    v = np.asarray(v, dtype=float)
    if threshold is None:
        threshold = 0.5 * (v.min() + v.max())
    k = np.flatnonzero((v[:-1] < threshold) & (v[1:] >= threshold))
    frac = (threshold - v[k]) / (v[k + 1] - v[k])
    return t[k] + frac * (t[k + 1] - t[k])


@dataclass
class Measurement:
    """A measured-like housing signal with its parts, tachometer and context.

    Attributes
    ----------
    t : ndarray
        Sample times. [s]
    fs : float
        Sampling rate. [Hz]
    x : ndarray
        Housing acceleration a_h = sync + tones + random + noise. [m/s^2]
    parts : dict
        "sync", "tones", "random", "noise": the four terms. [m/s^2]
    tach : ndarray
        Tachometer voltage. [V]
    tach_shaft : str
        Shaft the tachometer sits on.
    pulses : ndarray
        Tachometer pulse times found in `tach`. [s]
    shaft_hz : dict
        Mean rotation frequency of "pinion" and "wheel". [Hz]
    f_mesh : float
        Mean mesh frequency. [Hz]
    teeth : dict
        "pinion": z1, "wheel": z2.
    options : dict
        The settings used (housing, tones, random_level, snr_db, seed).
    meta : dict
        The `Result.meta` of the simulation.
    """

    t: np.ndarray
    fs: float
    x: np.ndarray
    parts: dict
    tach: np.ndarray
    tach_shaft: str
    pulses: np.ndarray
    shaft_hz: dict
    f_mesh: float
    teeth: dict
    options: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)

    @property
    def clean(self):
        """The synchronous part alone: the noise-free housing signal. [m/s^2]"""
        return self.parts["sync"]


def measure(result, *, housing=Housing(), tones=DEFAULT_TONES, random_level=0.2, snr_db=20.0,
            seed=0, tach_shaft="pinion", signal="Da"):
    """The measured-like housing signal of a simulation, with a tachometer.

    Parameters
    ----------
    result : gearcore.Result
        A simulation result on its uniform time grid (steady, or one operating
        period of the full run).
    housing : Housing or None
        The transfer path; None passes the signal unchanged (gain 1, no resonance).
    tones : sequence of (order, amplitude)
        Non-synchronous tones: frequency as a multiple of the mean pinion
        rotation frequency (non-integer for another shaft) [-], amplitude
        relative to rms of the synchronous part [-].
    random_level : float
        Rms of the random structure-borne part relative to rms of the
        synchronous part. [-]
    snr_db : float or None
        Power of the synchronous part over power of the sensor noise; None for
        no sensor noise. [dB]
    seed : int
        Seed of the tone phases, random part and noise.
    tach_shaft : {"pinion", "wheel"}
        Shaft carrying the once-per-revolution tachometer.
    signal : str
        The simulated signal taken as excitation (default "Da"). [m/s^2]

    Returns
    -------
    Measurement

    Raises
    ------
    ValueError
        A setting out of range (naming it), or a result whose time grid is
        not uniform.
    """
    _check_shaft(tach_shaft)
    t = np.asarray(result.t, dtype=float)
    if t.size < 16:
        raise ValueError(f"The result has {t.size} samples; allowed: at least 16.")
    dt = np.diff(t)
    dt_mean = dt.mean()
    if np.ptp(dt) > 1e-6 * dt_mean:
        raise ValueError("The result's samples are not uniform in time; select one operating "
                         "period (Result.select(period=4)) or use the steady scenario.")
    if not (isinstance(random_level, (int, float)) and math.isfinite(random_level)
            and random_level >= 0):
        raise ValueError(f"Parameter 'random_level' = {random_level!r}; allowed: random_level >= 0.")
    if snr_db is not None and not (isinstance(snr_db, (int, float)) and math.isfinite(snr_db)):
        raise ValueError(f"Parameter 'snr_db' = {snr_db!r}; allowed: a finite number of dB or None.")
    tones = tuple((float(k), float(a)) for k, a in tones)
    for k, a in tones:
        if not (k > 0 and a >= 0 and math.isfinite(k) and math.isfinite(a)):
            raise ValueError(f"Parameter 'tones' holds ({k!r}, {a!r}); allowed: (order > 0, "
                             f"amplitude >= 0) pairs.")
    fs = 1.0 / dt_mean
    z1, z2 = result.param_value("z1"), result.param_value("z2")
    phi2 = shaft_angle(result, "pinion")
    f1 = (phi2[-1] - phi2[0]) / (t[-1] - t[0]) / (2 * math.pi)
    u = result.meta["u"]
    excitation = np.asarray(result[signal], dtype=float)
    if housing is None:
        sync = excitation.copy()
    else:
        sync = housing_response(excitation, fs, housing.f_h, housing.zeta, housing.gain)
    rms_s = float(np.sqrt(np.mean(sync * sync)))
    ss_tones, ss_random, ss_noise = np.random.SeedSequence(seed).spawn(3)
    phases = np.random.default_rng(ss_tones).uniform(0, 2 * math.pi, len(tones))
    o = np.zeros_like(t)
    tt = t - t[0]
    for (k, a), ph in zip(tones, phases):
        # a*rms_s * cos(2*pi*k*f1*(t - t0) + ph), evaluated in place
        arg = np.multiply(2 * math.pi * k * f1, tt)
        arg += ph
        np.cos(arg, out=arg)
        arg *= a * rms_s
        o += arg
    if random_level > 0:
        w = np.random.default_rng(ss_random).standard_normal(t.size)
        if housing is not None:
            w = housing_response(w, fs, housing.f_h, housing.zeta, 1.0)
        q = random_level * rms_s * w / np.sqrt(np.mean(w * w))
    else:
        q = np.zeros_like(t)
    if snr_db is not None:
        n = rms_s * 10 ** (-snr_db / 20) * np.random.default_rng(ss_noise).standard_normal(t.size)
    else:
        n = np.zeros_like(t)
    angle = phi2 if tach_shaft == "pinion" else phi2 / u
    tach = tachometer(t, angle)
    return Measurement(
        t=t, fs=fs, x=sync + o + q + n, parts={"sync": sync, "tones": o, "random": q, "noise": n},
        tach=tach, tach_shaft=tach_shaft, pulses=pulse_times(t, tach),
        shaft_hz={"pinion": f1, "wheel": f1 / u}, f_mesh=f1 * z1,
        teeth={"pinion": z1, "wheel": z2},
        options={"housing": None if housing is None else vars(housing).copy(), "tones": tones,
                 "random_level": random_level, "snr_db": snr_db, "seed": seed, "signal": signal},
        meta=result.meta,
    )
