"""The gear's geometry and the quantities every part of the model derives from it.

docs/model.md section 3 (geometry) and section 10 (nominal load, mesh period).  Plain
functions of explicit inputs, SI inside; `geometry` reads them from a parameter set.
This module imports nothing of gearcore, so the parameter declaration can use it too.
"""

import math

__all__ = ["gear_geometry", "geometry", "nominal_load", "mesh_frequency", "mesh_period"]


def gear_geometry(z1, z2, module_mm, pressure_angle_deg):
    """Base radii, ratio and base pitch of the gear pair (docs/model.md 3).

    ``r1 = m*z1/2*cos(alpha)``, ``r2 = m*z2/2*cos(alpha)``, ``u = z2/z1``,
    ``p_b = 2*pi*r1/z1``.

    Parameters
    ----------
    z1, z2 : int
        Teeth of the pinion and the wheel. [-]
    module_mm : float
        Module. [mm]
    pressure_angle_deg : float
        Pressure angle alpha. [deg]

    Returns
    -------
    r1, r2 : float
        Base radii. [m]
    u : float
        Ratio z2/z1. [-]
    p_b : float
        Base pitch. [m]
    """
    alpha = math.radians(pressure_angle_deg)
    m = module_mm * 1e-3
    r1 = m * z1 / 2 * math.cos(alpha)
    r2 = m * z2 / 2 * math.cos(alpha)
    return r1, r2, z2 / z1, 2 * math.pi * r1 / z1


def geometry(p):
    """`gear_geometry` of a parameter set (anything with z1, z2, module_mm, pressure_angle_deg):
    (r1 [m], r2 [m], u [-], p_b [m])."""
    return gear_geometry(p.z1, p.z2, p.module_mm, p.pressure_angle_deg)


def nominal_load(load_factor, u, M_rated):
    """Nominal load moment at the driven machine ``M_rN = load_factor*u*M_rated`` (docs/model.md 10).

    Parameters
    ----------
    load_factor : float
        Load as a share of the motor's rated torque. [-]
    u : float
        Ratio z2/z1. [-]
    M_rated : float
        Rated torque of the motor. [N m]

    Returns
    -------
    M_rN : float
        [N m]; the motor then delivers M_rN/u, the mesh carries F_nom = M_rN/r2.
    """
    return load_factor * u * M_rated


def mesh_period(w_pinion, z1):
    """Mesh period ``T = 2*pi/(w*z1)`` of a pinion turning at `w_pinion` (docs/model.md 10).

    At the operating speed w_op this is the nominal mesh period T.  Works on arrays too.

    Parameters
    ----------
    w_pinion : float or ndarray
        Pinion speed. [rad/s]
    z1 : int
        Pinion teeth. [-]

    Returns
    -------
    T : float or ndarray
        [s]
    """
    return 2 * math.pi / (w_pinion * z1)


def mesh_frequency(w_pinion, z1):
    """Mesh frequency ``f_mesh = 1/T = w*z1/(2*pi)`` of a pinion turning at `w_pinion` [rad/s]. [Hz]"""
    return 1.0 / mesh_period(w_pinion, z1)
