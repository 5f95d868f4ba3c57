"""simulate(): parameters -> packed arrays -> compiled kernel -> Result (docs/model.md 10, 11)."""

import math
import time
from functools import lru_cache
from types import SimpleNamespace

import numpy as np

from . import kernel as K
from .geometry import geometry, mesh_period, nominal_load
from .mesh import mean_stiffness, mesh_stiffness, tooth_error, tooth_errors
from .modal import modes, natural_frequencies, stiffness_matrix
from .motor import breakdown_slip
from .params import GearboxParams
from .result import Result, output_signals
from .scenarios import MODE_FULL, MODE_STEADY, SCENARIOS, period_of, sample_times

__all__ = ["simulate", "SimulationError", "SimulationCancelled", "derived", "DERIVED_FROM", "pack",
           "initial_state", "run_kernel", "kernel_outputs", "tolerances", "max_step", "breakpoints",
           "DEFAULT_RTOL"]

#: Default relative tolerance of the integrator.
DEFAULT_RTOL = 1e-6
#: Default wall-time limit of one solve. [s]
DEFAULT_MAX_SECONDS = 60.0
#: Samples written per call of the kernel (between wall-time and progress checks).
CHUNK = 4096
#: Steps per call of the kernel at most, so the wall clock is checked even when a very
#: stiff set of parameters makes the steps tiny (about 5 ms of work).
PAUSE_STEPS = 20_000


class SimulationError(RuntimeError):
    """The solver stopped: non-finite state, step budget, step too small or wall time.

    Attributes
    ----------
    reason : str
        "non-finite state", "step budget", "step too small" or "wall time".
    t : float
        Simulated time reached. [s]
    """

    def __init__(self, reason, t, detail=""):
        self.reason = reason
        self.t = t
        super().__init__(f"Simulation stopped ({reason}) at t = {t:.6g} s{': ' + detail if detail else ''}")


class SimulationCancelled(SimulationError):
    """The progress callback asked the solve to stop."""

    def __init__(self, t):
        super().__init__("cancelled", t)


_STATUS_REASON = {
    K.STATUS_NONFINITE: ("non-finite state", "the state or its derivative became NaN or infinite"),
    K.STATUS_STEP_BUDGET: ("step budget", "the step budget was used up"),
    K.STATUS_STEP_TOO_SMALL: ("step too small", "the step size fell below 1e-14 of t"),
}


#: The parameters `derived` depends on: geometry, inertias, stiffnesses, motor and load.
DERIVED_FROM = ("z1", "z2", "module_mm", "pressure_angle_deg", "I_s", "I_1p", "I_2p", "I_m",
                "k1", "k2", "C", "g", "a_k", "b_k", "c_k", "n_sync_rpm", "n_rated_rpm",
                "M_rated", "breakdown_ratio", "load_factor")


def derived(p):
    """Quantities derived from the parameters (docs/model.md 3, 9, 10, 12) as a dict, SI.

    Computed once per set of the `DERIVED_FROM` values (the runs of a sweep over
    errors, faults, damping or seeds share them); the dict returned is the
    caller's own.
    """
    d = _derived(tuple(getattr(p, name) for name in DERIVED_FROM))
    return {**d, "natural_frequencies_hz": list(d["natural_frequencies_hz"])}


@lru_cache(maxsize=256)
def _derived(key):
    # from the DERIVED_FROM values alone: reading any other parameter fails here at once
    p = SimpleNamespace(**dict(zip(DERIVED_FROM, key)))
    r1, r2, u, p_b = geometry(p)
    M_rN = nominal_load(p.load_factor, u, p.M_rated)
    md = modes(p)
    w_op = md.w_op
    T = mesh_period(w_op, p.z1)
    # shortest natural period, with the full double-contact stiffness C
    Kmax = stiffness_matrix(p.k1, p.k2, p.C, r1, r2)
    f_max = float(natural_frequencies(Kmax, np.diag([p.I_s, p.I_1p, p.I_2p, p.I_m]))[0].max())
    return {
        "r1": r1, "r2": r2, "u": u, "p_b": p_b,
        "M_rN": M_rN, "F_nom": M_rN / r2,
        "C_m": mean_stiffness(p.C, p.g, p.a_k, p.b_k, p.c_k),
        "w_op": w_op, "n_op_rpm": w_op * 60 / (2 * math.pi),
        "T": T, "f_mesh": 1.0 / T,
        "natural_frequencies_hz": [float(v) for v in md.frequencies_hz],
        "mesh_mode": md.mesh_mode, "f_n": md.f_n, "T_n": md.T_n, "N": md.N,
        "f_max_hz": f_max,
    }


#: `tooth_errors` remembered per (e1_um, r, seed, z1): a seeded generator is built each
#: time otherwise (a fifth of the Python work of a steady solve).  Callers get a copy.
_tooth_errors = lru_cache(maxsize=256)(tooth_errors)


def pack(p, scenario, d=None):
    """The kernel's arrays (p, e, f, pits) for parameters `p` and a scenario."""
    d = derived(p) if d is None else d
    P = np.zeros(K.N_P)
    alpha = math.radians(p.pressure_angle_deg)
    P[K.P_Z1] = p.z1
    P[K.P_R1] = d["r1"]
    P[K.P_R2] = d["r2"]
    P[K.P_TANA] = math.tan(alpha)
    P[K.P_PB] = d["p_b"]
    P[K.P_IS], P[K.P_I1], P[K.P_I2], P[K.P_IM] = p.I_s, p.I_1p, p.I_2p, p.I_m
    P[K.P_K1], P[K.P_K2], P[K.P_CS] = p.k1, p.k2, p.C_s
    P[K.P_C], P[K.P_G] = p.C, p.g
    P[K.P_AK], P[K.P_BK], P[K.P_CK] = p.a_k, p.b_k, p.c_k
    P[K.P_CH], P[K.P_L] = p.C_h, p.l_um * 1e-6
    P[K.P_MU], P[K.P_VEPS], P[K.P_PP], P[K.P_AE] = p.mu, p.v_eps, p.pitch_point, p.a_e
    P[K.P_W0] = 2 * math.pi * p.n_sync_rpm / 60
    P[K.P_SB] = breakdown_slip(p.n_sync_rpm, p.n_rated_rpm, p.breakdown_ratio)
    P[K.P_MB] = p.breakdown_ratio * p.M_rated
    P[K.P_MODE] = MODE_STEADY if scenario == "steady" else MODE_FULL
    P[K.P_T1], P[K.P_T2], P[K.P_T3] = p.t_runup, p.t_free, p.t_ramp
    P[K.P_MI] = p.idle_load_factor * d["M_rN"]
    P[K.P_MRN] = d["M_rN"]
    P[K.P_INV_IS], P[K.P_INV_I1] = 1.0 / p.I_s, 1.0 / p.I_1p
    P[K.P_INV_I2], P[K.P_INV_IM] = 1.0 / p.I_2p, 1.0 / p.I_m
    P[K.P_INV_R2] = 1.0 / d["r2"]
    e = _tooth_errors(p.e1_um, p.r, p.seed, p.z1).copy()
    f = np.ones(p.z1)
    pits = []
    for fault in p.faults:
        if fault["kind"] == "stiffness":
            f[fault["tooth"]] *= fault["factor"]
        elif fault["kind"] == "broken":
            f[fault["tooth"]] = 0.0
        else:
            pits.append((fault["tooth"], fault["depth_um"] * 1e-6, fault["start"], fault["end"]))
    pits = np.array(pits, dtype=float).reshape(-1, 4)
    return P, e, f, pits


def initial_state(p, scenario, d, P, e, f, pits):
    """Initial integrated state z (see `kernel`) of a scenario (docs/model.md 10)."""
    z = np.zeros(K.N_STATE)
    if scenario == "full":
        return z
    w_op, u, r2 = d["w_op"], d["u"], d["r2"]
    Csz0 = mesh_stiffness(0.0, 0, p.z1, p.C, p.g, p.a_k, p.b_k, p.c_k, f)
    Er0 = tooth_error(0.0, 0, e, p.a_e, pits)
    if Csz0 <= 0.0:
        raise ValueError("Parameter 'faults': tooth 0 and its neighbour leave no mesh stiffness at "
                         "the start of the steady run; allowed: a fault combination that keeps "
                         "stiffness at tau = 0.")
    x0 = p.l_um * 1e-6 - Er0 + d["F_nom"] / Csz0
    phi1 = d["M_rN"] / (u * p.k1)
    phi3 = -x0 / r2
    phi4 = phi3 - d["M_rN"] / p.k2
    z[0] = 0.0
    z[1] = phi1 - 0.0
    z[2] = x0
    z[3] = phi3 - phi4
    z[4] = z[5] = w_op
    z[6] = z[7] = w_op / u
    return z


def to_internal(Y, r1, r2):
    """States [phi2, q1, x, q3, w1, w2, w3, w4] (rows) in the kernel's integrated layout.

    The kernel integrates [phi2, q1, x, q3, w2, s1 = w1 - w2, v = r1*w2 - r2*w3,
    s3 = w3 - w4] (see `kernel`).
    """
    Y = np.asarray(Y, dtype=float)
    Z = np.empty_like(Y)
    Z[..., 0:4] = Y[..., 0:4]
    Z[..., 4] = Y[..., 5]
    Z[..., 5] = Y[..., 4] - Y[..., 5]
    Z[..., 6] = r1 * Y[..., 5] - r2 * Y[..., 6]
    Z[..., 7] = Y[..., 6] - Y[..., 7]
    return Z


def to_public(Z, r1, r2):
    """The kernel's integrated states back as [phi2, q1, x, q3, w1, w2, w3, w4] (rows)."""
    Y = np.empty_like(Z)
    Y[..., 0:4] = Z[..., 0:4]
    Y[..., 5] = Z[..., 4]
    Y[..., 4] = Z[..., 4] + Z[..., 5]
    Y[..., 6] = (r1 * Z[..., 4] - Z[..., 6]) / r2
    Y[..., 7] = Y[..., 6] - Z[..., 7]
    return Y


def max_step(d):
    """Largest step: an eighth of the shorter of the mesh period and the shortest natural period. [s]"""
    return min(d["T"], 1.0 / d["f_max_hz"]) / 8.0


#: Error control (see `tolerances` and `kernel.integrate`).  The error of each state is
#: held to rtol of the range the state has spanned so far in the run (RANGE_RELATIVE 1:
#: the mesh deflection and the three rates, which swing about a static value or zero and
#: whose swing the outputs show) or of its size (0: the shaft twists, whose static part
#: is what K_d1 and A_d divide by, and the pinion speed), plus an absolute floor of
#: rtol*FLOOR of a natural scale.  The rates' natural scale is their state's static value
#: times RATE_SCALE times the fastest natural angular frequency.  Measured on the
#: randomised oracle cases and the default runs (docs/model.md, "Accuracy and time").
RATE_SCALE = 3.0
FLOOR = 1e-2
RANGE_RELATIVE = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0])
#: The friction's sign change gets stops (`breakpoints`) when narrower than this share
#: of the largest step.
STOP_THR = 0.1


def tolerances(p, d, rtol):
    """Absolute tolerance of each integrated state (the kernel's layout): rtol times its scale.

    phi2 has only this (a tenth of a mesh period times rtol).  For the others it is a
    floor under the relative part (see `RANGE_RELATIVE`): FLOOR times the static value
    under the nominal load of the twists and the mesh deflection, and for their rates
    the same times RATE_SCALE times the fastest natural angular frequency.
    """
    q1 = d["M_rN"] / (d["u"] * p.k1)   # shaft twist q1
    x = d["F_nom"] / d["C_m"]          # mesh deflection x: the static deflection
    q3 = d["M_rN"] / p.k2              # shaft twist q3
    omega = RATE_SCALE * 2 * math.pi * d["f_max_hz"]
    # the twist rate s1 also makes the coupling moment C_s*s1: its scale is at most the
    # rate whose coupling moment is the nominal input moment
    s1 = q1 * omega if p.C_s <= 0.0 else min(q1 * omega, q1 * p.k1 / p.C_s)
    scale = np.array([
        2 * math.pi / p.z1 * 0.1,  # phi2: absolute only (a tenth of a mesh period)
        q1 * FLOOR, x * FLOOR, q3 * FLOOR,
        d["w_op"],                 # pinion speed w2
        s1 * FLOOR, x * omega * FLOOR, q3 * omega * FLOOR,
    ])
    return rtol * scale


#: Where steps end inside the friction's sign change, in widths of its tanh from the pitch point.
FRICTION_STOPS = (-8.0, -4.0, -2.0, -1.0, 0.0, 1.0, 2.0, 4.0, 8.0)


def breakpoints(p, d=None):
    """Positions in the mesh period where the right-hand side has a kink (sorted, in [0, 1)).

    Besides the kinks of the stiffness, the error and the pits: stops inside the
    friction's sign change at the pitch point (docs/model.md 7).  tanh(v_s/v_eps) turns
    over a few v_eps of sliding speed, and near the pitch point v_s changes by
    (w2 + w3)*p_b per mesh period, so at the operating speed the turn is a band of
    width wd = v_eps/((w2 + w3)*p_b) in tau.  A step that holds the whole band sees
    the turn at one or two of its stages; its error estimate is then no guide (found
    with v_eps = 2e-3 m/s: 3 to 20 % of Dv's range at every tolerance).  Steps end at
    pitch_point + k*wd for k in `FRICTION_STOPS`, so that each piece of the turn is
    smooth on the scale of its own step and the error control sees it; a turn wider
    than `STOP_THR` of the largest step needs no stops.
    """
    d = derived(p) if d is None else d
    b = [0.0, p.a_e, p.a_k, p.b_k, p.c_k, p.c_k + p.b_k - p.a_k]
    if p.mu > 0.0:
        wd = p.v_eps / ((d["w_op"] * (1.0 + 1.0 / d["u"])) * d["p_b"])
        if wd < STOP_THR * max_step(d) / d["T"]:
            b += [p.pitch_point + k * wd for k in FRICTION_STOPS]
    for fault in p.faults:
        if fault["kind"] == "pitting":
            s0, s1 = fault["start"], fault["end"]
            b += [s0, s1, min(s0 + 0.02, s1), max(s1 - 0.02, s0), 0.5 * (s0 + s1)]
    return np.unique(np.mod(np.array(b, dtype=float), 1.0))


def run_kernel(P, e, f, pits, z0, t_out, *, rtol, brk=None, atol, h_max, max_steps=None,
               max_seconds=DEFAULT_MAX_SECONDS, progress=None, wall0=None):
    """Integrate packed arrays from z0 at t = 0 and return the states on `t_out`.

    The low-level entry used by `simulate` and by tests that switch parts of the
    model off directly in the packed array (see `kernel` for the layout).

    ``z0`` and the states returned are [phi2, q1, x, q3, w1, w2, w3, w4]; ``atol``
    is in the kernel's layout (`tolerances`).

    Returns
    -------
    Y : ndarray (n, 8)
        State at each sample.
    stats : ndarray (3,)
        Accepted steps, rejected steps, RHS evaluations.
    """
    Z, stats = _run_kernel(P, e, f, pits, to_internal(z0, P[K.P_R1], P[K.P_R2]), t_out, rtol=rtol,
                           brk=brk, atol=atol, h_max=h_max, max_steps=max_steps,
                           max_seconds=max_seconds, progress=progress, wall0=wall0)
    return to_public(Z, P[K.P_R1], P[K.P_R2]), stats


def _run_kernel(P, e, f, pits, z0, t_out, *, rtol, brk=None, atol, h_max, max_steps=None,
                max_seconds=DEFAULT_MAX_SECONDS, progress=None, wall0=None):
    """`run_kernel` in the kernel's own layout of states (z0 and the states returned)."""
    wall0 = time.perf_counter() if wall0 is None else wall0
    n = t_out.size
    if max_steps is None:
        max_steps = int(50 * t_out[-1] / h_max) + 100_000
    z = np.array(z0, dtype=float)
    brk = np.zeros(0) if brk is None else np.asarray(brk, dtype=float)
    Y = np.empty((n, K.N_STATE))
    stats = np.zeros(3, dtype=np.int64)
    span = np.array([z, z, RANGE_RELATIVE], dtype=float)
    k1 = np.empty(K.N_STATE)
    K.rhs(0.0, z, P, e, f, pits, k1)
    stats[2] += 1
    t, h, i_out = 0.0, h_max / 10.0, 0
    limit = math.inf if max_seconds is None else max_seconds
    while i_out < n:
        i_stop = min(i_out + CHUNK, n)
        pause = int(stats[0] + stats[1]) + PAUSE_STEPS
        status, t, h, i_out = K.integrate(t, z, h, k1, t_out, i_out, i_stop, Y, P, e, f, pits,
                                          brk, rtol, atol, h_max, max_steps, pause, stats, span)
        if status not in (K.STATUS_OK, K.STATUS_PAUSE):
            reason, detail = _STATUS_REASON[status]
            raise SimulationError(reason, t, detail)
        if time.perf_counter() - wall0 > limit and i_out < n:
            raise SimulationError("wall time", t, f"the limit of {max_seconds:g} s was exceeded")
        if progress is not None and progress(i_out / n) is False:
            raise SimulationCancelled(t)
    return Y, stats


def kernel_outputs(P, e, f, pits, t_out, Y):
    """Columns (F, F_t, M1, M_h, M2, dw2/dt, dw3/dt, tau, tooth) at each sample.

    ``Y``: states as `run_kernel` returns them.
    """
    return _kernel_outputs(P, e, f, pits, t_out, to_internal(Y, P[K.P_R1], P[K.P_R2]))


def _kernel_outputs(P, e, f, pits, t_out, Z):
    # column-major: each output (a signal of the Result) contiguous
    out = np.empty((9, t_out.size)).T
    K.sample_outputs(t_out, np.ascontiguousarray(Z), P, e, f, pits, out)
    return out


#: Most samples one run may record: its signals, states and outputs take about 300 bytes
#: a sample (5 million: about 1.5 GB).  The dashboard's own limit is lower.
MAX_SAMPLES = 5_000_000


def check_samples(p, scenario, T):
    """Raise ValueError, naming the parameters that set it, if a run would record more than
    `MAX_SAMPLES` samples (found before anything is allocated)."""
    if scenario == "steady":
        n = p.show_mesh * p.samples_per_mesh
        why = f"show_mesh x samples_per_mesh = {p.show_mesh} x {p.samples_per_mesh}"
    else:
        t_end = p.t_runup + p.t_free + p.t_ramp + p.t_const
        n = int(t_end / T * p.samples_per_mesh) + 1
        why = (f"{t_end:g} s (t_runup + t_free + t_ramp + t_const) at {p.samples_per_mesh} "
               f"samples_per_mesh per mesh period of {T * 1e3:.4g} ms (z1, n_sync_rpm)")
    if n > MAX_SAMPLES:
        raise ValueError(f"The {scenario} run would record {n:,} samples ({why}); allowed: at most "
                         f"{MAX_SAMPLES:,}. Lower samples_per_mesh, "
                         + ("show_mesh." if scenario == "steady" else "the period durations."))


def simulate(params=None, scenario="steady", *, rtol=DEFAULT_RTOL, max_seconds=DEFAULT_MAX_SECONDS,
             max_steps=None, progress=None, **overrides):
    """Solve the model for one scenario (docs/model.md 10) and return its outputs (docs/model.md 11).

    Parameters
    ----------
    params : GearboxParams or dict, optional
        The parameters (defaults if omitted).
    scenario : {"steady", "full"}
        ``steady``: settle then record at the operating point; ``full``: the
        paper's four operating periods from rest.
    rtol : float
        Relative tolerance of the integrator (absolute tolerances scale with it). [-]
    max_seconds : float
        Wall-time limit; beyond it a `SimulationError` ("wall time") is raised. [s]
    max_steps : int, optional
        Step budget (accepted + rejected); default 50 times the steps at the largest step.
    progress : callable, optional
        Called as ``progress(fraction)`` between chunks; returning False cancels
        the solve (`SimulationCancelled`).
    **overrides
        Parameter values that replace those of `params`.

    Returns
    -------
    Result

    Raises
    ------
    ValueError
        Bad parameters or scenario (the message names the parameter).
    SimulationError
        The solver stopped; says why and at which simulated time.
    """
    wall0 = time.perf_counter()
    if scenario not in SCENARIOS:
        raise ValueError(f"Unknown scenario '{scenario}'; allowed: {', '.join(SCENARIOS)}.")
    # A plain snapshot of the validated values: later changes to the caller's object do
    # not reach this run, and no Parameterized is built on the hot path (a dict, as a
    # sweep passes, is checked without building one; `Result.params` builds it on demand).
    if params is None:
        values = GearboxParams.validated(overrides)
    elif isinstance(params, GearboxParams):
        values = (params.copy(**overrides) if overrides else params).to_dict()
    elif isinstance(params, dict):
        values = GearboxParams.validated({**params, **overrides})
    else:
        raise ValueError(f"params must be a GearboxParams or a dict, not {type(params).__name__}.")
    p = SimpleNamespace(**values)
    if not (isinstance(rtol, float) and 1e-12 <= rtol <= 1e-2):
        raise ValueError(f"rtol = {rtol!r}; allowed: a float, 1e-12 <= rtol <= 1e-2.")
    if not (max_seconds is None or (isinstance(max_seconds, (int, float)) and max_seconds > 0)):
        raise ValueError(f"max_seconds = {max_seconds!r}; allowed: a positive number of seconds.")
    d = derived(p)
    check_samples(p, scenario, d["T"])
    P, e, f, pits = pack(p, scenario, d)
    r1, r2 = d["r1"], d["r2"]
    z = to_internal(initial_state(p, scenario, d, P, e, f, pits), r1, r2)
    t_out = sample_times(scenario, d["T"], p)
    n = t_out.size
    atol = tolerances(p, d, rtol)
    h_max = max_step(d)
    Z, stats = _run_kernel(P, e, f, pits, z, t_out, brk=breakpoints(p, d), rtol=rtol, atol=atol,
                           h_max=h_max, max_steps=max_steps, max_seconds=max_seconds,
                           progress=progress, wall0=wall0)
    out = _kernel_outputs(P, e, f, pits, t_out, Z)
    if scenario == "steady":
        period = np.full(n, 4, dtype=np.int8)
    else:
        period = period_of(t_out, p.t_runup, p.t_free, p.t_ramp)
    signals, A = output_signals(t_out, period, out, Z, r1, r2, d["F_nom"], d["M_rN"] / d["u"], p.A,
                                scenario)
    meta = {k: v for k, v in d.items() if k != "f_max_hz"}
    meta.update({
        "scenario": scenario,
        "A": A,
        "tooth_errors_um": [float(v) * 1e6 for v in e],
        "solver": {
            "method": "Dormand-Prince 5(4), dense output of order 4",
            "rtol": rtol, "h_max": h_max,
            "accepted_steps": int(stats[0]), "rejected_steps": int(stats[1]),
            "rhs_evaluations": int(stats[2]),
            "wall_time_s": time.perf_counter() - wall0,
        },
    })
    return Result(signals, meta, values)
