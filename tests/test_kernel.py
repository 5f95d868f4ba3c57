"""The compiled kernel's shortcut for the contact state against the full check (Eq. 4).

`kernel.contact_bounds` gives mesh deflections beyond which the contact side is known
without evaluating the mesh position and the tooth error; the integrator trusts it at
every step.  Checked here against `contact_state` and `mesh.tooth_error` evaluated over
every tooth and a fine grid of mesh positions.
"""

import math
import sys

import numpy as np
import pytest

import gearcore.model.kernel  # noqa: F401
from gearcore.model.mesh import tooth_error

K = sys.modules["gearcore.model.kernel"]


def random_mesh(seed):
    """Packed parameters, tooth errors (either sign) and pits of one random case."""
    rng = np.random.default_rng(seed)
    z1 = int(rng.integers(12, 60))
    p = np.zeros(K.N_P)
    p[K.P_Z1] = z1
    p[K.P_AE] = rng.uniform(0.05, 0.95)
    p[K.P_L] = rng.choice([0.0, rng.uniform(0.0, 200e-6)])
    e1 = rng.uniform(-60e-6, 60e-6)
    e = (1.0 - rng.uniform(0, 1) * (1.0 - rng.random(z1))) * e1
    pits = []
    for _ in range(int(rng.integers(0, 4))):
        s0 = rng.uniform(0.0, 0.8)
        pits.append((int(rng.integers(0, z1)), rng.uniform(0.0, 40e-6), s0,
                     min(1.0, s0 + rng.uniform(0.05, 0.4))))
    return p, e, np.array(pits, dtype=float).reshape(-1, 4)


@pytest.mark.parametrize("seed", range(40))
def test_contact_side_beyond_the_bounds_is_the_full_checks_at_every_mesh_position(seed):
    p, e, pits = random_mesh(seed)
    z1 = int(p[K.P_Z1])
    x_drive, x_back = K.contact_bounds(p, e, pits)
    taus = np.linspace(0.0, 1.0, 400, endpoint=False)
    er = np.array([[tooth_error(tau, i, e, p[K.P_AE], pits) for tau in taus] for i in range(z1)])
    # the bounds enclose every error the mesh can produce, beyond the clearance
    assert x_drive >= p[K.P_L] - er.min()
    assert x_back <= -p[K.P_L] - er.max()
    # and the full check agrees just beyond them, on every tooth and position
    for x, side in ((x_drive * (1 + 1e-12) + 1e-300, 1), (x_back * (1 + 1e-12) - 1e-300, -1)):
        for i in range(z1):
            for tau in taus[::8]:
                phi2 = (i + tau) * 2 * math.pi / z1
                assert K.contact_state(phi2, x, p, e, pits) == side


def test_contact_bounds_without_pits_are_the_errors_extremes():
    """Not vacuous: with no pits the bounds sit at the clearance plus the largest error
    of each sign (so the drive side under load, x about l + F/C, is decided at once)."""
    p, e, _ = random_mesh(3)
    p[K.P_L] = 100e-6
    e = np.abs(e) + 1e-6
    x_drive, x_back = K.contact_bounds(p, e, np.zeros((0, 4)))
    assert x_drive == pytest.approx(100e-6, rel=1e-8)
    assert x_back == pytest.approx(-100e-6 - e.max(), rel=1e-8)
