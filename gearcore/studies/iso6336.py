"""The dynamic factor K_v of ISO 6336-1, method B, for the model's gear pair.

ISO 6336-1 (clause 6, method B) estimates the internal dynamic factor from the
resonance ratio N = n1/n_E1 of a two-mass model of the pinion and the wheel
and from the tooth deviations and stiffness.  Beside the model's peak K_d
against N (the resonance curve, docs/diagnostics.md) it shows what a gear
designer's rating would assume.

Inputs taken from `GearboxParams` (our choices where the model and the
standard describe the gear differently)
------------------------------------------------------------------------
=================  =========================================================
ISO quantity       taken as
=================  =========================================================
c' b               single-pair stiffness of the model, (1 - g)*C [N/m]
eps_alpha          2 - (c_k - a_k): one plus the double-contact share of the
                   stiffness pulse, measured at mid-ramp [-]; eps_gamma =
                   eps_alpha (spur gears)
c_gamma_alpha b    c' b (0.75 eps_alpha + 0.25) (ISO's relation) [N/m]
m_red b            m1 m2 / (m1 + m2), m_i = I_ip / r_bi^2: the model's
                   inertias on the base circles [kg]
n1                 pinion speed at the operating point [rpm]
F_t                reference-circle tangential force F_nom cos(alpha) [N]
K_A                1: the model's nominal load is the load [-]
f_pb,eff           max |e_i - e_(i+1)| over neighbouring pinion teeth (the
                   tooth-to-tooth change of the error amplitudes) [um]
f_f,eff            |e1_um|, the error function's amplitude [um]
y_p, y_f           0 (no running-in allowance)
C_a                0 (the model has no tip relief), so B_k = 1
b                  10 module (a usual face width; it enters only N_S
                   through F_t K_A / b) [mm]
=================  =========================================================

Method B (ISO 6336-1:2006 6.5.9; equation numbers of that edition)::

    n_E1 = 30000/(pi z1) sqrt(c_gamma_alpha / m_red)              (6)
    N = n1 / n_E1                                                  (9)
    N_S = 0.5 + 0.35 sqrt(F_t K_A / b / 100)  if F_t K_A/b < 100 N/mm, else 0.85
    B_p = c' f_pb,eff / (K_A F_t / b)                              (15)
    B_f = c' f_f,eff / (K_A F_t / b)                               (16)
    B_k = |1 - c' C_a / (K_A F_t / b)|                             (17)
    N <= N_S          K_v = N (C_v1 B_p + C_v2 B_f + C_v3 B_k) + 1  (13, 14)
    N_S < N <= 1.15   K_v = C_v1 B_p + C_v2 B_f + C_v4 B_k + 1     (20)
    1.15 < N < 1.5    linear between K_v(1.15) and K_v(1.5)        (22)
    N >= 1.5          K_v = C_v5 B_p + C_v6 B_f + C_v7             (21)

with the coefficients C_v1..C_v7 of `cv_coefficients`.  The standard's
formula is used as it stands: in the supercritical range it may fall below 1.

Reference: ISO 6336-1:2006, "Calculation of load capacity of spur and helical
gears - Part 1: Basic principles, introduction and general influence factors",
clause 6.5 (method B).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..model.geometry import geometry, nominal_load
from ..model.mesh import tooth_errors

__all__ = ["KvInputs", "inputs_from_params", "cv_coefficients", "kv_method_b", "dynamic_factor",
           "resonance_speed_rpm"]


@dataclass(frozen=True)
class KvInputs:
    """The gear pair as method B sees it (SI, whole face width)."""

    #: Pinion teeth. [-]
    z1: int
    #: Single-pair stiffness c' b. [N/m]
    c_single: float
    #: Mesh stiffness c_gamma_alpha b. [N/m]
    c_gamma: float
    #: Transverse contact ratio (= total contact ratio for spur gears). [-]
    eps_gamma: float
    #: Reduced mass of the pair on the line of action. [kg]
    m_red: float
    #: Tangential force at the reference circle. [N]
    F_t: float
    #: Effective base pitch deviation. [um]
    f_pb_um: float
    #: Effective profile form deviation. [um]
    f_f_um: float
    #: Tip relief. [um]
    C_a_um: float = 0.0
    #: Application factor. [-]
    K_A: float = 1.0
    #: Face width (enters N_S only). [mm]
    b_mm: float = 80.0

    def as_dict(self):
        return asdict(self)


def inputs_from_params(p, face_width_mm=None, K_A=1.0, f_pb_um=None, f_f_um=None, C_a_um=0.0):
    """`KvInputs` for a `GearboxParams` (see the module table for each choice).

    Parameters
    ----------
    p : GearboxParams
    face_width_mm : float, optional
        Face width b; default 10 module. [mm]
    K_A : float
        Application factor. [-]
    f_pb_um, f_f_um : float, optional
        Effective deviations; defaults from the tooth errors (module table). [um]
    C_a_um : float
        Tip relief. [um]
    """

    r1, r2, u, _ = geometry(p)
    alpha = math.radians(p.pressure_angle_deg)
    F_nom = nominal_load(p.load_factor, u, p.M_rated) / r2
    eps = 2.0 - (p.c_k - p.a_k)
    c_single = (1.0 - p.g) * p.C
    m1, m2 = p.I_1p / r1 ** 2, p.I_2p / r2 ** 2
    if f_pb_um is None:
        e = np.asarray(tooth_errors(p.e1_um, p.r, p.seed, p.z1)) * 1e6
        f_pb_um = float(np.max(np.abs(e - np.roll(e, -1))))
    if f_f_um is None:
        f_f_um = abs(p.e1_um)
    return KvInputs(z1=p.z1, c_single=c_single, c_gamma=c_single * (0.75 * eps + 0.25),
                    eps_gamma=eps, m_red=m1 * m2 / (m1 + m2), F_t=F_nom * math.cos(alpha),
                    f_pb_um=float(f_pb_um), f_f_um=float(f_f_um), C_a_um=float(C_a_um),
                    K_A=float(K_A),
                    b_mm=float(10 * p.module_mm if face_width_mm is None else face_width_mm))


def cv_coefficients(eps_gamma):
    """C_v1 .. C_v7 of method B for a total contact ratio eps_gamma > 1. [-]"""
    e = float(eps_gamma)
    if not e > 1.0:
        raise ValueError(f"Parameter 'eps_gamma' = {eps_gamma!r}; allowed: eps_gamma > 1.")
    cv1, cv5 = 0.32, 0.47
    if e <= 2.0:
        cv2, cv3, cv4, cv6 = 0.34, 0.23, 0.90, 0.47
    else:
        cv2 = 0.57 / (e - 0.3)
        cv3 = 0.096 / (e - 1.56)
        cv4 = (0.57 - 0.05 * e) / (e - 1.44)
        cv6 = 0.12 / (e - 1.74)
    if e <= 1.5:
        cv7 = 0.75
    elif e <= 2.5:
        cv7 = 0.125 * math.sin(math.pi * (e - 2.0)) + 0.875
    else:
        cv7 = 1.0
    return cv1, cv2, cv3, cv4, cv5, cv6, cv7


def kv_method_b(N, B_p, B_f, B_k, eps_gamma, N_S=0.85):
    """K_v of method B at resonance ratio(s) N. [-]

    Parameters
    ----------
    N : float or array_like
        Resonance ratio n1/n_E1. [-]
    B_p, B_f, B_k : float
        Non-dimensional deviation and tip-relief parameters (ISO Eqs. 15-17). [-]
    eps_gamma : float
        Total contact ratio. [-]
    N_S : float
        Lower limit of the main resonance range. [-]
    """
    cv1, cv2, cv3, cv4, cv5, cv6, cv7 = cv_coefficients(eps_gamma)
    N = np.asarray(N, dtype=float)
    sub = N * (cv1 * B_p + cv2 * B_f + cv3 * B_k) + 1.0
    main = cv1 * B_p + cv2 * B_f + cv4 * B_k + 1.0
    sup = cv5 * B_p + cv6 * B_f + cv7
    inter = sup + (main - sup) / 0.35 * (1.5 - N)
    kv = np.where(N <= N_S, sub, np.where(N <= 1.15, main, np.where(N < 1.5, inter, sup)))
    return float(kv) if kv.ndim == 0 else kv


def resonance_speed_rpm(inp):
    """Resonance speed n_E1 of the pinion (ISO Eq. 6, in SI). [rpm]"""
    return 30.0 / (math.pi * inp.z1) * math.sqrt(inp.c_gamma / inp.m_red)


def dynamic_factor(n1_rpm, inp):
    """K_v by method B at pinion speed(s) `n1_rpm` for the gear `inp`.

    Parameters
    ----------
    n1_rpm : float or array_like
        Pinion speed. [rpm]
    inp : KvInputs

    Returns
    -------
    dict
        "K_v", "N" (ISO's resonance ratio), "n_E1" [rpm], "N_S", "B_p", "B_f", "B_k".
    """
    w = inp.K_A * inp.F_t  # K_A F_t; per face width below
    w_per_mm = w / inp.b_mm
    N_S = 0.5 + 0.35 * math.sqrt(w_per_mm / 100.0) if w_per_mm < 100.0 else 0.85
    B_p = inp.c_single * inp.f_pb_um * 1e-6 / w
    B_f = inp.c_single * inp.f_f_um * 1e-6 / w
    B_k = abs(1.0 - inp.c_single * inp.C_a_um * 1e-6 / w)
    n_E1 = resonance_speed_rpm(inp)
    N = np.asarray(n1_rpm, dtype=float) / n_E1
    kv = kv_method_b(N, B_p, B_f, B_k, inp.eps_gamma, N_S)
    return {"K_v": kv, "N": float(N) if N.ndim == 0 else N, "n_E1": n_E1, "N_S": N_S,
            "B_p": B_p, "B_f": B_f, "B_k": B_k}
