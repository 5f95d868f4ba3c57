"""The mesh: stiffness, load sharing, tooth errors, pitting and the backlash force.

docs/model.md sections 3-6 and 8; paper Eq. 1, Eq. 4 and Fig. 8(a, b).  Every
function here is small and pure and compiled with numba, so that the solver's
kernel calls exactly these functions and a user can call them from Python
with scalars to plot or check one shape.
"""

import math

import numpy as np
from numba import njit

__all__ = [
    "mesh_position",
    "single_contact_pulse",
    "load_sharing",
    "shared_stiffness",
    "mesh_stiffness",
    "error_shape",
    "pitting_window",
    "pitting_depth",
    "tooth_error",
    "tooth_errors",
    "backlash_force",
    "mean_stiffness",
]


@njit(cache=True, error_model="numpy", inline="always")
def mesh_position(phi2, z1):
    """Position inside the mesh period and the tooth pair in mesh (docs/model.md 3).

    Parameters
    ----------
    phi2 : float
        Pinion angle measured from the start of the run. [rad]
    z1 : int
        Number of pinion teeth. [-]

    Returns
    -------
    tau : float
        Position inside the current mesh period, in [0, 1). [-]
    i : int
        Pinion tooth whose pair is in mesh, 0..z1-1. [-]
    """
    pom = phi2 * z1 / (2.0 * math.pi)
    k = math.floor(pom)
    tau = pom - k
    if tau >= 1.0:  # rounding of pom - floor(pom) for pom just below an integer
        tau = 0.0
        k += 1
    return tau, int(k) % z1


@njit(cache=True, error_model="numpy", inline="always")
def single_contact_pulse(tau, a_k, b_k, c_k):
    """Single-contact pulse h(tau) of the stiffness function (paper Fig. 8a; docs/model.md 5).

    0 in double contact, rising linearly from ``a_k`` to 1 at ``b_k``, 1 until
    ``c_k``, falling linearly to 0 at ``c_k + (b_k - a_k)``; ``a_k == b_k``
    makes the ramps steps.

    Parameters
    ----------
    tau : float
        Position inside the mesh period. [-]
    a_k, b_k, c_k : float
        Shape parameters, 0 <= a_k <= b_k <= c_k, c_k + b_k - a_k <= 1. [-]

    Returns
    -------
    h : float
        Share of single contact, 0..1. [-]
    """
    ramp = b_k - a_k
    if tau < a_k:
        return 0.0
    if tau < b_k:
        return (tau - a_k) / ramp
    if tau < c_k:
        return 1.0
    if tau < c_k + ramp:
        return 1.0 - (tau - c_k) / ramp
    return 0.0


@njit(cache=True, error_model="numpy", inline="always")
def load_sharing(tau, i, z1, a_k, b_k, c_k, f):
    """Load sharing between the pair in mesh and its neighbour (docs/model.md 8).

    Pair ``i`` shares the load with the leaving pair ``j = i-1`` before the
    middle of single contact ``tau_m = (b_k + c_k)/2`` and with the entering
    pair ``j = i+1`` after it; pair ``i``'s share of the contact is
    ``sigma = (1 + h)/2``.

    Parameters
    ----------
    tau : float
        Position inside the mesh period. [-]
    i : int
        Tooth pair in mesh. [-]
    z1 : int
        Number of pinion teeth. [-]
    a_k, b_k, c_k : float
        Stiffness shape parameters. [-]
    f : ndarray
        Stiffness factor of each pinion tooth (1 healthy, 0 broken). [-]

    Returns
    -------
    h : float
        Single-contact pulse. [-]
    sigma : float
        Share of pair i. [-]
    j : int
        Neighbour pair. [-]
    leaving : bool
        True if the neighbour is the pair leaving mesh (j = i-1). [-]
    """
    h = single_contact_pulse(tau, a_k, b_k, c_k)
    sigma = 0.5 * (1.0 + h)
    leaving = tau < 0.5 * (b_k + c_k)
    if leaving:
        j = (i - 1) % z1
    else:
        j = (i + 1) % z1
    return h, sigma, j, leaving


@njit(cache=True, error_model="numpy", inline="always")
def shared_stiffness(C, g, h, sigma, f_i, f_j):
    """Mesh stiffness from the load sharing: ``Csz = C*(1 - g*h)*(sigma*f_i + (1 - sigma)*f_j)``.

    docs/model.md 5 and 8.  The one place of the equation: `mesh_stiffness` and the
    kernel's forces (after their `load_sharing`) both call it.

    Parameters
    ----------
    C : float
        Double-pair (maximum) mesh stiffness. [N/m]
    g : float
        Relative drop in single-pair contact. [-]
    h : float
        Single-contact pulse. [-]
    sigma : float
        Share of the pair in mesh. [-]
    f_i, f_j : float
        Stiffness factors of the pair in mesh and of its neighbour. [-]

    Returns
    -------
    Csz : float
        Mesh stiffness. [N/m]
    """
    return C * (1.0 - g * h) * (sigma * f_i + (1.0 - sigma) * f_j)


@njit(cache=True, error_model="numpy", inline="always")
def mesh_stiffness(tau, i, z1, C, g, a_k, b_k, c_k, f):
    """Mesh stiffness Csz(tau, i) (paper Fig. 8a; docs/model.md 5 and 8).

    ``Csz = C*(1 - g*h(tau)) * (sigma*f_i + (1 - sigma)*f_j)``; for a healthy
    gear (all f = 1) this is ``C*(1 - g*h(tau))``.

    Parameters
    ----------
    tau : float
        Position inside the mesh period. [-]
    i : int
        Tooth pair in mesh. [-]
    z1 : int
        Number of pinion teeth. [-]
    C : float
        Double-pair (maximum) mesh stiffness. [N/m]
    g : float
        Relative drop in single-pair contact. [-]
    a_k, b_k, c_k : float
        Shape parameters. [-]
    f : ndarray
        Stiffness factor of each pinion tooth. [-]

    Returns
    -------
    Csz : float
        Mesh stiffness. [N/m]
    """
    h, sigma, j, leaving = load_sharing(tau, i, z1, a_k, b_k, c_k, f)
    return shared_stiffness(C, g, h, sigma, f[i], f[j])


@njit(cache=True, error_model="numpy", inline="always")
def error_shape(tau, a_e):
    """Triangular error function over one mesh period (paper Fig. 8b; docs/model.md 6).

    Rises from 0 at tau = 0 to 1 at tau = ``a_e`` and falls back to 0 at tau = 1.

    Parameters
    ----------
    tau : float
        Position inside the mesh period. [-]
    a_e : float
        Position of the maximum, 0 < a_e < 1. [-]

    Returns
    -------
    float
        Error relative to the tooth's amplitude e_i. [-]
    """
    if tau < a_e:
        return tau / a_e
    return (1.0 - tau) / (1.0 - a_e)


@njit(cache=True, error_model="numpy", inline="always")
def pitting_window(tau, s0, s1):
    """Shape of a pit over the mesh period (docs/model.md 8).

    ``w = min(1, (tau - s0)/0.02, (s1 - tau)/0.02)`` for s0 < tau < s1, 0 elsewhere.

    Parameters
    ----------
    tau : float
        Position inside the mesh period. [-]
    s0, s1 : float
        Start and end of the pit, 0 <= s0 < s1 <= 1. [-]

    Returns
    -------
    float
        Relative depth, 0..1. [-]
    """
    if tau <= s0 or tau >= s1:
        return 0.0
    return min(1.0, (tau - s0) / 0.02, (s1 - tau) / 0.02)


@njit(cache=True, error_model="numpy", inline="always")
def pitting_depth(tau, i, pits):
    """Total pit depth of tooth pair ``i`` at ``tau`` (docs/model.md 8: pits on one tooth add).

    Parameters
    ----------
    tau : float
        Position inside the mesh period. [-]
    i : int
        Tooth pair in mesh. [-]
    pits : ndarray, shape (n, 4)
        Rows of (tooth, depth [m], start, end).

    Returns
    -------
    float
        Depth by which the error function is lowered. [m]
    """
    d = 0.0
    for k in range(pits.shape[0]):
        if int(pits[k, 0]) == i:
            d += pits[k, 1] * pitting_window(tau, pits[k, 2], pits[k, 3])
    return d


@njit(cache=True, error_model="numpy", inline="always")
def tooth_error(tau, i, e, a_e, pits):
    """Displacement error Er(tau, i) of pair ``i`` (paper Eq. 1, Fig. 8b; docs/model.md 6, 8).

    Parameters
    ----------
    tau : float
        Position inside the mesh period. [-]
    i : int
        Tooth pair in mesh. [-]
    e : ndarray
        Per-tooth error amplitudes e_i. [m]
    a_e : float
        Position of the error maximum. [-]
    pits : ndarray, shape (n, 4)
        Pits as rows of (tooth, depth [m], start, end).

    Returns
    -------
    Er : float
        Transmission error along the line of action. [m]
    """
    return e[i] * error_shape(tau, a_e) - pitting_depth(tau, i, pits)


def tooth_errors(e1_um, r, seed, z1):
    """Per-tooth error amplitudes e_i = [1 - r*(1 - l_i)]*e1 (paper Eq. 1; docs/model.md 6).

    Parameters
    ----------
    e1_um : float
        Maximum tooth error e1. [um]
    r : float
        Coefficient of random tooth-to-tooth change, 0..1. [-]
    seed : int
        Seed of ``numpy.random.default_rng``; the same seed gives the same teeth. [-]
    z1 : int
        Number of pinion teeth. [-]

    Returns
    -------
    ndarray, shape (z1,)
        Error amplitude of each pinion tooth. [m]
    """
    l = np.random.default_rng(seed).random(z1)
    return (1.0 - r * (1.0 - l)) * e1_um * 1e-6


@njit(cache=True, error_model="numpy", inline="always")
def backlash_force(x, l, Er, Csz):
    """Elastic inter-teeth force with backlash (paper Eq. 4; docs/model.md 4).

    ``F = Csz * max(x - l + Er, min(x + l + Er, 0))``: zero while
    ``|x + Er| < l``, positive on the drive side, negative on the back side.

    Parameters
    ----------
    x : float
        Line-of-action displacement r1*phi2 - r2*phi3. [m]
    l : float
        Half clearance. [m]
    Er : float
        Transmission error. [m]
    Csz : float
        Mesh stiffness. [N/m]

    Returns
    -------
    F : float
        Elastic mesh force. [N]
    """
    return Csz * max(x - l + Er, min(x + l + Er, 0.0))


def mean_stiffness(C, g, a_k, b_k, c_k):
    """Mean of the healthy stiffness C*(1 - g*h) over a mesh period (docs/model.md 12). [N/m]

    The pulse h has area (c_k - b_k) + (b_k - a_k) = c_k - a_k over one period.
    """
    return C * (1.0 - g * (c_k - a_k))
