"""Parameter sets drawn at random over the whole parameter box, for the oracle comparison.

Every parameter is drawn from its declared bounds (log-uniform where the declaration
marks a log scale, uniform otherwise); the stiffness shape (a_k <= b_k <= c_k,
c_k + b_k - a_k <= 1), the motor (n_rated < n_sync, load below breakdown) and the
friction arms are drawn so that the cross-conditions hold, and a draw that still
breaks one is drawn again.  Faults cycle through none, crack, broken tooth and
pitting.

One limit is not the model's but the oracle's: plain Python at rtol 1e-10 costs
about 10 ms per period of the fastest motion.  The fastest rate of a draw is the
largest |eigenvalue| of its linearised system (mesh stiffness C, mesh damping C_h,
coupling damping C_s, both shafts, the motor's slope, the friction's sign change); a draw whose shortest time scale is below
`MIN_STEPS_PER_MESH`'s share of the mesh period would need thousands of oracle steps
per mesh period and is drawn again.  The recorded stretch is then as many mesh
periods as `BUDGET` fast time scales allow (at least 2, at most 10), after a settling
stretch of at most 4 mesh periods: enough to cover several tooth pairs and the
start-up transient from the approximate steady state, which is the hardest part for
an integrator.
"""

import math

import numpy as np

from gearcore.model.params import GearboxParams, check_conditions
from gearcore.model.simulate import derived

#: Fast time scales (1/|eigenvalue|) allowed per mesh period.
MAX_RATE_PER_MESH = 600.0
#: Fast time scales of the whole recorded run (settle + show) at most.
BUDGET = 2500.0

FAULT_CYCLE = ("none", "stiffness", "broken", "pitting")


def _declared(name):
    par = GearboxParams.param[name]
    return par.bounds, bool((par.metadata or {}).get("log"))


def _uniform(rng, name, lo=None, hi=None):
    (blo, bhi), log = _declared(name)
    lo = blo if lo is None else lo
    hi = bhi if hi is None else hi
    if log and lo > 0:
        return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))
    return float(rng.uniform(lo, hi))


def fastest_rate(v):
    """Largest |eigenvalue| [1/s] of the linearised model with full mesh stiffness and damping."""
    alpha = math.radians(v["pressure_angle_deg"])
    m = v["module_mm"] * 1e-3
    r1 = m * v["z1"] / 2 * math.cos(alpha)
    r2 = m * v["z2"] / 2 * math.cos(alpha)
    M = np.diag([v["I_s"], v["I_1p"], v["I_2p"], v["I_m"]])
    mesh = np.array([0.0, r1, -r2, 0.0])
    K = np.zeros((4, 4))
    K[0:2, 0:2] += v["k1"] * np.array([[1, -1], [-1, 1]])
    K[2:4, 2:4] += v["k2"] * np.array([[1, -1], [-1, 1]])
    K += v["C"] * np.outer(mesh, mesh)
    D = v["C_h"] * np.outer(mesh, mesh)
    D[0:2, 0:2] += v["C_s"] * np.array([[1, -1], [-1, 1]])
    # the motor's slope at small slip and the friction's steep sign change act as dampers too
    w0 = 2 * math.pi * v["n_sync_rpm"] / 60
    lam = v["breakdown_ratio"]
    s_b = (1 - v["n_rated_rpm"] / v["n_sync_rpm"]) * (lam + math.sqrt(lam * lam - 1))
    D[0, 0] += 2 * lam * v["M_rated"] / (s_b * w0)
    F_nom = v["load_factor"] * v["z2"] / v["z1"] * v["M_rated"] / r2
    rho = np.array([0.0, r1 * math.tan(alpha), -r2 * math.tan(alpha), 0.0])
    D += v["mu"] * F_nom / v["v_eps"] * np.outer(rho, rho)
    Minv = np.diag(1.0 / np.diag(M))
    A = np.block([[np.zeros((4, 4)), np.eye(4)], [-Minv @ K, -Minv @ D]])
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def _draw_one(rng, fault_kind):
    v = {}
    v["z1"] = int(rng.integers(8, 151))
    v["z2"] = int(rng.integers(8, 401))
    for name in ("module_mm", "pressure_angle_deg", "I_s", "I_1p", "I_2p", "I_m", "k1", "k2", "C",
                 "g", "C_h", "l_um", "mu", "v_eps", "e1_um", "r", "M_rated"):
        v[name] = _uniform(rng, name)
    # the end of the range of r (each tooth's error anywhere between 0 and e1) in a fifth
    if rng.random() < 0.2:
        v["r"] = 1.0
    # coupling damping: 0 in a quarter of the draws (the paper's value), else log-uniform 1..1e5
    v["C_s"] = 0.0 if rng.random() < 0.25 else float(10 ** rng.uniform(0.0, 5.0))
    # stiffness shape inside the triangle a_k <= b_k <= c_k, c_k + (b_k - a_k) <= 1
    a = rng.uniform(0.0, 0.5)
    ramp = rng.uniform(0.0, 0.25)
    c = rng.uniform(a + ramp, 1.0 - ramp)
    v["a_k"], v["b_k"], v["c_k"] = float(a), float(a + ramp), float(c)
    v["a_e"] = float(rng.uniform(0.02, 0.98))
    v["pitch_point"] = float(rng.uniform(0.0, 1.0))
    v["seed"] = int(rng.integers(0, 2**32))
    v["n_sync_rpm"] = _uniform(rng, "n_sync_rpm")
    v["n_rated_rpm"] = float(v["n_sync_rpm"] * rng.uniform(0.85, 0.995))
    v["breakdown_ratio"] = float(rng.uniform(1.2, 5.0))
    v["load_factor"] = float(rng.uniform(0.01, min(3.0, 0.95 * v["breakdown_ratio"])))
    z1 = v["z1"]
    tooth = int(rng.integers(0, z1))
    if fault_kind == "stiffness":
        v["faults"] = [{"kind": "stiffness", "tooth": tooth, "factor": float(rng.uniform(0.0, 1.0))}]
    elif fault_kind == "broken":
        v["faults"] = [{"kind": "broken", "tooth": tooth}]
    elif fault_kind == "pitting":
        s0 = float(rng.uniform(0.0, 0.8))
        v["faults"] = [{"kind": "pitting", "tooth": tooth, "depth_um": float(rng.uniform(0.0, 30.0)),
                        "start": s0, "end": float(rng.uniform(s0 + 0.05, 1.0))}]
    else:
        v["faults"] = []
    return v


def draw_cases(n, seed=20261216):
    """`n` parameter dicts (complete, validated) drawn with `seed`; see the module doc."""
    rng = np.random.default_rng(seed)
    cases = []
    while len(cases) < n:
        kind = FAULT_CYCLE[len(cases) % len(FAULT_CYCLE)]
        v = _draw_one(rng, kind)
        full = {**GearboxParams().to_dict(), **v}
        try:
            check_conditions(full)
            GearboxParams.validated(v)
        except ValueError:
            continue
        if kind != "none" and v["faults"][0]["tooth"] == 0:
            continue              # the steady start needs stiffness at tooth 0
        d = derived(GearboxParams(**v))
        T = d["T"]
        per_mesh = fastest_rate(full) * T
        if per_mesh > MAX_RATE_PER_MESH:
            continue
        periods = int(max(3, min(10 + 4, BUDGET / max(per_mesh, 1e-9))))
        settle = min(4, periods // 3)
        v["settle_mesh"] = settle
        v["show_mesh"] = min(10, periods - settle)
        v["samples_per_mesh"] = 128
        cases.append(v)
    return cases
