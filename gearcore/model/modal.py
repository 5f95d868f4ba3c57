"""Linear modal analysis of the four-inertia model (docs/model.md 12).

Undamped, teeth in contact, mean mesh stiffness C_m, no motor slope and no
friction.  The mesh mode is the one whose mesh strain energy is the largest
share of its total strain energy; its frequency f_n and period T_n = 1/f_n set
the resonance ratio N = f_mesh/f_n.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from .geometry import geometry, mesh_frequency, nominal_load
from .mesh import mean_stiffness
from .motor import operating_speed
from .params import GearboxParams

__all__ = ["Modes", "modes", "stiffness_matrix", "natural_frequencies"]


def stiffness_matrix(k1, k2, C_mesh, r1, r2):
    """Stiffness matrix K of (phi1, phi2, phi3, phi4): shafts k1, k2 and the mesh C_mesh.

    Parameters
    ----------
    k1, k2 : float
        Shaft stiffnesses. [N m/rad]
    C_mesh : float
        Mesh stiffness along the line of action. [N/m]
    r1, r2 : float
        Base radii. [m]
    """
    K = np.zeros((4, 4))
    K[0, 0] += k1
    K[0, 1] -= k1
    K[1, 0] -= k1
    K[1, 1] += k1
    g = np.array([0.0, r1, -r2, 0.0])  # x = g . phi
    K += C_mesh * np.outer(g, g)
    K[2, 2] += k2
    K[2, 3] -= k2
    K[3, 2] -= k2
    K[3, 3] += k2
    return K


def natural_frequencies(K, M):
    """Natural frequencies [Hz] and M-normalised mode shapes (columns) of K v = w^2 M v.

    M is diagonal (the four inertias), so the problem is symmetric after scaling by
    M^(-1/2): (M^-1/2 K M^-1/2) u = w^2 u, v = M^-1/2 u.
    """
    s = 1.0 / np.sqrt(np.diag(M))
    lam, U = np.linalg.eigh(s[:, None] * K * s[None, :])
    lam = np.clip(lam, 0.0, None)
    return np.sqrt(lam) / (2 * math.pi), s[:, None] * U


@dataclass(frozen=True)
class Modes:
    """Result of the modal analysis (docs/model.md 12)."""

    #: Natural frequencies, ascending (the first is the rigid-body mode, 0). [Hz]
    frequencies_hz: np.ndarray
    #: Mode shapes as columns, M-normalised, over (phi1..phi4). [-]
    shapes: np.ndarray
    #: Index of the mesh mode in `frequencies_hz`. [-]
    mesh_mode: int
    #: Share of mesh strain energy in each mode's strain energy. [-]
    mesh_energy_share: np.ndarray
    #: Mean mesh stiffness used. [N/m]
    C_m: float
    #: Mesh frequency at the operating point. [Hz]
    f_mesh: float
    #: Operating speed of the motor. [rad/s]
    w_op: float
    extra: dict = field(default_factory=dict)

    @property
    def f_n(self):
        """Frequency of the mesh mode. [Hz]"""
        return float(self.frequencies_hz[self.mesh_mode])

    @property
    def T_n(self):
        """Period of the mesh mode. [s]"""
        return 1.0 / self.f_n

    @property
    def N(self):
        """Resonance ratio f_mesh/f_n. [-]"""
        return self.f_mesh / self.f_n

    def to_dict(self):
        return {
            "frequencies_hz": [float(v) for v in self.frequencies_hz],
            "mesh_mode": int(self.mesh_mode),
            "mesh_energy_share": [float(v) for v in self.mesh_energy_share],
            "f_n": self.f_n,
            "T_n": self.T_n,
            "C_m": float(self.C_m),
            "f_mesh": float(self.f_mesh),
            "N": self.N,
        }


def modes(params=None, **overrides):
    """Natural frequencies, mesh mode, T_n and resonance ratio (docs/model.md 12).

    Parameters
    ----------
    params : GearboxParams, optional
        Defaults if omitted; ``overrides`` change single values.

    Returns
    -------
    Modes
    """

    p = GearboxParams() if params is None else params
    if overrides:
        p = p.copy(**overrides)
    r1, r2, u, _ = geometry(p)
    C_m = mean_stiffness(p.C, p.g, p.a_k, p.b_k, p.c_k)
    K = stiffness_matrix(p.k1, p.k2, C_m, r1, r2)
    M = np.diag([p.I_s, p.I_1p, p.I_2p, p.I_m])
    f_hz, V = natural_frequencies(K, M)
    gvec = np.array([0.0, r1, -r2, 0.0])
    share = np.zeros(4)
    for k in range(4):
        v = V[:, k]
        total = v @ K @ v
        share[k] = C_m * (gvec @ v) ** 2 / total if total > 0 else 0.0
    nonzero = f_hz > 1e-6 * max(f_hz.max(), 1e-300)
    cand = np.where(nonzero, share, -1.0)
    mesh_mode = int(np.argmax(cand))
    M_rN = nominal_load(p.load_factor, u, p.M_rated)
    w_op = operating_speed(M_rN / u, p.n_sync_rpm, p.n_rated_rpm, p.M_rated, p.breakdown_ratio)
    f_mesh = mesh_frequency(w_op, p.z1)
    return Modes(frequencies_hz=f_hz, shapes=V, mesh_mode=mesh_mode, mesh_energy_share=share,
                 C_m=C_m, f_mesh=f_mesh, w_op=w_op)
