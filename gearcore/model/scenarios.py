"""Load schedule, initial states and sample grids of the two scenarios (docs/model.md 10, 11).

- ``steady``: starts at the operating point under the nominal load, lets
  ``settle_mesh`` mesh periods pass unrecorded, records ``show_mesh`` periods.
  Every sample carries period number 4.
- ``full``: the paper's four operating periods (Fig. 9a) from rest: (1) run-up
  and (2) free rotation under an idle drag, (3) load rising linearly to the
  nominal load, (4) constant nominal load.
"""

import math

import numpy as np
from numba import njit

__all__ = ["SCENARIOS", "load_torque", "period_of", "sample_times"]

#: The scenario names and what each is.
SCENARIOS = {
    "steady": "Steady operation at the operating point under nominal load (period 4 only).",
    "full": "Four periods from rest: run-up, free rotation, rising load, constant load.",
}

MODE_STEADY = 0
MODE_FULL = 1


@njit(cache=True, error_model="numpy", inline="always")
def load_torque(t, w4, mode, t1, t2, t3, M_i, M_rN):
    """Load moment M_r(t) at the driven machine (docs/model.md 10; paper Fig. 9a).

    Parameters
    ----------
    t : float
        Time from the start of the run. [s]
    w4 : float
        Speed of the driven machine. [rad/s]
    mode : int
        0 steady (always M_rN), 1 full (four periods).
    t1, t2, t3 : float
        Durations of run-up, free rotation and load ramp. [s]
    M_i : float
        Idle drag, opposing motion in periods 1 and 2. [N m]
    M_rN : float
        Nominal load. [N m]

    Returns
    -------
    M_r : float
        Load moment. [N m]
    """
    if mode == MODE_STEADY:
        return M_rN
    if t < t1 + t2:
        return M_i * math.tanh(w4 / 0.1)
    if t < t1 + t2 + t3:
        return M_i + (M_rN - M_i) * (t - t1 - t2) / t3
    return M_rN


def period_of(t, t_runup, t_free, t_ramp):
    """Operating period 1-4 of each sample time (docs/model.md 10). [-]"""
    t = np.asarray(t)
    b1 = t_runup
    b2 = b1 + t_free
    b3 = b2 + t_ramp
    return np.where(t < b1, 1, np.where(t < b2, 2, np.where(t < b3, 3, 4))).astype(np.int8)


def sample_times(scenario, T, p):
    """Sample grid t_k = t_start + k*T/samples_per_mesh (docs/model.md 11). [s]

    Parameters
    ----------
    scenario : {"steady", "full"}
    T : float
        Nominal mesh period. [s]
    p : GearboxParams
    """
    dt = T / p.samples_per_mesh
    if scenario == "steady":
        k = np.arange(p.show_mesh * p.samples_per_mesh)
        return p.settle_mesh * T + k * dt
    t_end = p.t_runup + p.t_free + p.t_ramp + p.t_const
    n = int(math.floor(t_end / dt * (1 + 1e-12))) + 1
    t = np.arange(n) * dt
    return t[t <= t_end * (1 + 1e-12)]
