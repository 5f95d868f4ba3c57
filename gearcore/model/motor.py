"""Induction motor: Kloss characteristic and operating point (docs/model.md 9, 10)."""

import math

from numba import njit

__all__ = ["kloss_torque", "breakdown_slip", "operating_slip", "operating_speed",
           "rated_speed_keeping_slip"]


@njit(cache=True, error_model="numpy", inline="always")
def kloss_torque(w1, w0, s_b, M_b):
    """Motor torque by Kloss's formula (docs/model.md 9).

    ``M_s = 2*M_b*s*s_b/(s^2 + s_b^2)`` with slip ``s = (w0 - w1)/w0``.

    Parameters
    ----------
    w1 : float
        Rotor speed. [rad/s]
    w0 : float
        Synchronous speed. [rad/s]
    s_b : float
        Breakdown slip. [-]
    M_b : float
        Breakdown torque. [N m]

    Returns
    -------
    M_s : float
        Motor torque. [N m]
    """
    s = (w0 - w1) / w0
    return 2.0 * M_b * s * s_b / (s * s + s_b * s_b)


def breakdown_slip(n_sync_rpm, n_rated_rpm, breakdown_ratio):
    """Breakdown slip ``s_b = s_n*(lambda + sqrt(lambda^2 - 1))`` (docs/model.md 9). [-]"""
    s_n = 1.0 - n_rated_rpm / n_sync_rpm
    lam = breakdown_ratio
    return s_n * (lam + math.sqrt(lam * lam - 1.0))


def operating_slip(M, M_b, s_b):
    """Slip where the Kloss torque equals ``M``, on the stable branch (docs/model.md 10). [-]

    The smaller root ``s = s_b*(q - sqrt(q^2 - 1))``, ``q = M_b/M``, of the Kloss
    quadratic; it needs 0 < M < M_b (checked by the callers).

    Parameters
    ----------
    M : float
        Torque the motor delivers. [N m]
    M_b : float
        Breakdown torque. [N m]
    s_b : float
        Breakdown slip (`breakdown_slip`). [-]
    """
    q = M_b / M
    return s_b * (q - math.sqrt(q * q - 1.0))


def rated_speed_keeping_slip(n_sync_rpm, n_sync_rpm_before, n_rated_rpm_before):
    """The rated speed that keeps the rated slip s_n = 1 - n_rated/n_sync when n_sync changes. [rpm]

    A change of the synchronous speed alone (a motor with another number of pole pairs,
    or one fed at another frequency) keeps its rated slip, so the rated speed follows:
    ``n_rated = n_sync*(n_rated_before/n_sync_before)`` (docs/model.md 9).  The
    dashboard's n_sync slider and the speed sweeps (`gearcore.studies.sweep.resonance_points`)
    move both speeds so.

    Parameters
    ----------
    n_sync_rpm : float
        The new synchronous speed. [rpm]
    n_sync_rpm_before, n_rated_rpm_before : float
        The synchronous and rated speed before the change. [rpm]
    """
    return n_sync_rpm * (n_rated_rpm_before / n_sync_rpm_before)


def operating_speed(M, n_sync_rpm, n_rated_rpm, M_rated, breakdown_ratio):
    """Motor speed where the Kloss torque equals ``M`` on the stable branch (docs/model.md 10).

    Solves ``M_s(w) = M`` between the breakdown speed and w0: the smaller root
    ``s = s_b*(M_b/M - sqrt((M_b/M)^2 - 1))`` of the Kloss quadratic.

    Parameters
    ----------
    M : float
        Torque the motor must deliver, M_rN/u. [N m]
    n_sync_rpm, n_rated_rpm : float
        Synchronous and rated speed. [rpm]
    M_rated : float
        Rated torque. [N m]
    breakdown_ratio : float
        M_b/M_rated. [-]

    Returns
    -------
    w_op : float
        Operating speed. [rad/s]

    Raises
    ------
    ValueError
        If M reaches the breakdown torque (no operating point).
    """
    M_b = breakdown_ratio * M_rated
    if not 0.0 < M < M_b:
        raise ValueError(f"Parameter 'load_factor': the load needs {M:g} N m from the motor, "
                         f"allowed below the breakdown torque {M_b:g} N m.")
    s = operating_slip(M, M_b, breakdown_slip(n_sync_rpm, n_rated_rpm, breakdown_ratio))
    w0 = 2.0 * math.pi * n_sync_rpm / 60.0
    return w0 * (1.0 - s)
