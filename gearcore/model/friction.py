"""Tooth friction of both pairs in contact (paper Eq. 2, Figs. 7b and 8c; docs/model.md 7)."""

import math

from numba import njit

__all__ = ["friction_moments"]


@njit(cache=True, error_model="numpy", inline="always")
def friction_moments(F, tau, i, j, leaving, sigma, f, w2, w3, r1, r2, tan_alpha, p_b,
                     pitch_point, mu, v_eps):
    """Friction moments M_tz1 (pinion) and M_tz2 (wheel) of the two pairs (docs/model.md 7).

    The elastic force splits by stiffness, ``F_i = F*sigma*f_i/(sigma*f_i +
    (1-sigma)*f_j)``, ``F_j = F - F_i``.  A pair whose contact lies ``s`` from the
    pitch point along the line of action has arms ``rho1 = r1*tan(alpha) + s``,
    ``rho2 = r2*tan(alpha) - s``, slides at ``v_s = w2*rho1 - w3*rho2`` and
    carries the friction force ``T = -mu*|F_pair|*tanh(v_s/v_eps)``.

    Parameters
    ----------
    F : float
        Elastic mesh force. [N]
    tau : float
        Position inside the mesh period. [-]
    i, j : int
        Pair in mesh and its neighbour. [-]
    leaving : bool
        True if j = i-1 is the pair leaving mesh, False if j = i+1 is entering. [-]
    sigma : float
        Share of pair i, (1 + h)/2. [-]
    f : ndarray
        Stiffness factor of each pinion tooth. [-]
    w2, w3 : float
        Pinion and wheel speeds. [rad/s]
    r1, r2 : float
        Base radii. [m]
    tan_alpha : float
        Tangent of the pressure angle. [-]
    p_b : float
        Base pitch. [m]
    pitch_point : float
        Position of the pitch point in the mesh period. [-]
    mu : float
        Friction coefficient. [-]
    v_eps : float
        Smoothing speed of the sign change. [m/s]

    Returns
    -------
    M_tz1, M_tz2 : float
        Friction moments on pinion and wheel, entering the equations of motion as
        ``+M_tz1`` and ``-M_tz2``. [N m]

    Notes
    -----
    ``M_tz1*w2 - M_tz2*w3 = T_i*v_s,i + T_j*v_s,j <= 0``: friction always dissipates.
    """
    if mu == 0.0 or F == 0.0:
        return 0.0, 0.0
    wi = sigma * f[i]
    den = wi + (1.0 - sigma) * f[j]
    if den <= 0.0:
        return 0.0, 0.0
    F_i = F * wi / den
    F_j = F - F_i
    s_i = (tau - pitch_point) * p_b
    s_j = s_i + p_b if leaving else s_i - p_b
    b1 = r1 * tan_alpha
    b2 = r2 * tan_alpha
    rho1_i = b1 + s_i
    rho2_i = b2 - s_i
    rho1_j = b1 + s_j
    rho2_j = b2 - s_j
    T_i = -mu * abs(F_i) * math.tanh((w2 * rho1_i - w3 * rho2_i) / v_eps)
    T_j = -mu * abs(F_j) * math.tanh((w2 * rho1_j - w3 * rho2_j) / v_eps)
    return T_i * rho1_i + T_j * rho1_j, T_i * rho2_i + T_j * rho2_j
