"""Physics checks of gearcore against independent truths (MODEL.md).

Each test compares the compiled solver with something it does not share code
with: an analytic result (a static equilibrium, the natural frequencies of a
linear system computed here with scipy), a conservation law (energy with the
dissipation integrated here from MODEL.md's formulas), or an exact property of
Eq. 4 (no force inside the clearance).  Parts of the model are switched off in
the packed parameter array (`gearcore.model.kernel` P_* constants) where MODEL.md has
no parameter for it (the motor, the load).
"""

import math
import sys

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose
from scipy.integrate import simpson

import gearcore
from gearcore.model import kernel as K
from oracle import model as om

S = sys.modules["gearcore.model.simulate"]      # the module (gearcore.simulate is the function)

# kernel state z = [phi2, q1 = phi1 - phi2, x = r1*phi2 - r2*phi3, q3 = phi3 - phi4, w1..w4]
Z_PHI2, Z_Q1, Z_X, Z_Q3, Z_W1, Z_W2, Z_W3, Z_W4 = range(8)
# kernel_outputs columns
O_F, O_FT, O_M1, O_MH, O_M2, O_DW2, O_DW3, O_TAU, O_TOOTH = range(9)


# --- helpers ---------------------------------------------------------------------------

def free_run(p, z0, t_out, rtol=1e-9, scenario="steady", motor=False, load=False):
    """Integrate the compiled kernel from z0 with the motor and/or the load switched off.

    Returns (Y, out): kernel states and kernel_outputs columns at t_out.
    """
    d = S.derived(p)
    P, e, f, pits = S.pack(p, scenario, d)
    P = P.copy()
    if not motor:
        P[K.P_MB] = 0.0                 # breakdown torque 0: no motor torque
    if not load:
        P[K.P_MODE] = 0.0               # steady load law: M_r = M_rN constant ...
        P[K.P_MRN] = 0.0                # ... = 0
    Y, _ = S.run_kernel(P, e, f, pits, np.asarray(z0, float), np.asarray(t_out, float),
                        rtol=rtol, atol=S.tolerances(p, d, rtol), h_max=S.max_step(d),
                        max_seconds=120.0)
    out = S.kernel_outputs(P, e, f, pits, np.asarray(t_out, float), Y)
    return Y, out


def geometry(p):
    g = om.geometry(p.to_dict())
    return g["r1"], g["r2"]


def eigen(p, C_mesh):
    """Independent modal analysis of MODEL.md 12: (frequencies [Hz], mesh mode index)."""
    v = p.to_dict()
    r1, r2 = geometry(p)
    k1, k2 = v["k1"], v["k2"]
    Kmat = np.array([
        [k1, -k1, 0.0, 0.0],
        [-k1, k1 + C_mesh * r1 ** 2, -C_mesh * r1 * r2, 0.0],
        [0.0, -C_mesh * r1 * r2, k2 + C_mesh * r2 ** 2, -k2],
        [0.0, 0.0, -k2, k2],
    ])
    Mmat = np.diag([v["I_s"], v["I_1p"], v["I_2p"], v["I_m"]])
    lam, vecs = scipy.linalg.eigh(Kmat, Mmat)
    freqs = np.sqrt(np.clip(lam, 0.0, None)) / (2 * np.pi)
    share = np.array([C_mesh * (r1 * vv[1] - r2 * vv[2]) ** 2 / (vv @ Kmat @ vv)
                      if freqs[j] > 1e-3 * freqs.max() else -1.0
                      for j, vv in enumerate(vecs.T)])
    return freqs, int(np.argmax(share))


def dominant_frequency(sig, dt, pad=16):
    """Peak of the Hann-windowed, zero-padded spectrum, refined by a parabola on log|X|."""
    x = (sig - sig.mean()) * np.hanning(sig.size)
    n = pad * sig.size
    X = np.abs(np.fft.rfft(x, n))
    k = int(np.argmax(X[1:-1])) + 1
    a, b, c = np.log(X[k - 1:k + 2])
    delta = 0.5 * (a - c) / (a - 2 * b + c)
    return (k + delta) / (n * dt)


def energy(p, Y, C_mesh, l):
    """Total mechanical energy: kinetic + shafts + mesh (C*contact deflection^2/2), no Er."""
    v = p.to_dict()
    x = Y[:, Z_X]
    delta = np.maximum(x - l, np.minimum(x + l, 0.0))
    kin = 0.5 * (v["I_s"] * Y[:, Z_W1] ** 2 + v["I_1p"] * Y[:, Z_W2] ** 2
                 + v["I_2p"] * Y[:, Z_W3] ** 2 + v["I_m"] * Y[:, Z_W4] ** 2)
    pot = 0.5 * (v["k1"] * Y[:, Z_Q1] ** 2 + v["k2"] * Y[:, Z_Q3] ** 2 + C_mesh * delta ** 2)
    return kin + pot


def rigid_energy(p, Y):
    """Kinetic energy of the rigid-body mode (w1 = w2 = W, w3 = w4 = W*r1/r2).

    Without friction and external moments its momentum is conserved, so this part
    of the energy is constant and the rest (the vibration) is conserved alone.
    """
    v = p.to_dict()
    r1, r2 = geometry(p)
    rho = r1 / r2
    mode = np.array([1.0, 1.0, rho, rho])
    Mvec = np.array([v["I_s"], v["I_1p"], v["I_2p"], v["I_m"]])
    W = (Y[:, Z_W1:Z_W4 + 1] * Mvec) @ mode / (Mvec @ mode ** 2)
    return 0.5 * (Mvec @ mode ** 2) * W ** 2


def rotating_start(p, w, x0, q1=0.0, q3=0.0):
    """z0 rotating rigidly at pinion speed w, with a mesh displacement x0 and shaft twists."""
    r1, r2 = geometry(p)
    return np.array([0.0, q1, x0, q3, w, w, w * r1 / r2, w * r1 / r2])


# --- (i) static equilibrium ------------------------------------------------------------

def test_Kd_is_one_steady_without_stiffness_variation_error_and_friction():
    """g = 0, e1 = 0, mu = 0: the steady start is the static equilibrium, Kd = 1."""
    r = gearcore.simulate(scenario="steady", g=0.0, e1_um=0.0, mu=0.0)
    err = np.max(np.abs(r.Kd - 1.0))
    assert err <= 1e-4, f"max |Kd - 1| = {err:.3e}"
    assert_allclose(r.w1, r.meta["w_op"], rtol=1e-6, err_msg="motor speed left the operating point")
    assert_allclose(r.M2, r.meta["M_rN"], rtol=1e-4, err_msg="output shaft moment is not M_rN")


# --- (ii) free vibration frequency = mesh mode -------------------------------------------

def test_free_vibration_frequency_equals_mesh_mode_default():
    """Undamped free vibration in permanent contact (l = 0, g = 0, e = 0, motor and load off):
    the dominant frequency of F is the mesh-mode frequency of an eigen analysis written here."""
    p = gearcore.GearboxParams(g=0.0, e1_um=0.0, l_um=0.0, C_s=0.0, C_h=0.0, mu=0.0)
    C = p.C
    freqs, j = eigen(p, C)
    f_mesh_mode = freqs[j]
    z0 = np.zeros(8)
    z0[Z_X] = 10e-6
    dt = 1.0 / (16 * f_mesh_mode)
    t_out = np.arange(int(0.25 / dt)) * dt             # ~580 periods of the mesh mode
    _, out = free_run(p, z0, t_out)
    f_dom = dominant_frequency(out[:, O_F], dt)
    assert abs(f_dom / f_mesh_mode - 1) < 5e-3, (
        f"dominant F frequency {f_dom:.2f} Hz vs mesh mode {f_mesh_mode:.2f} Hz (eigen, C = {C:g})")
    md = gearcore.modes(p)
    assert md.mesh_mode == j, f"gearcore mesh mode {md.mesh_mode}, eigen here {j}"
    assert abs(f_dom / md.f_n - 1) < 5e-3, f"dominant {f_dom:.2f} Hz vs gearcore f_n {md.f_n:.2f} Hz"
    assert_allclose(md.frequencies_hz[1:], freqs[1:], rtol=1e-9,
                    err_msg="gearcore.modes vs eigen analysis here (C_m = C with g = 0)")
    assert_allclose(md.C_m, C, rtol=1e-12)


def test_modes_match_independent_eigen_default():
    """Default set: C_m = C*(1 - g*mean(h)) = C*(1 - g*(c_k - a_k)); MODEL.md 13 quotes 0, 79,
    212, 2334 Hz (mesh mode last) and C_m = 1.68e9 N/m."""
    p = gearcore.GearboxParams()
    C_m = p.C * (1.0 - p.g * (p.c_k - p.a_k))
    freqs, j = eigen(p, C_m)
    md = gearcore.modes(p)
    assert_allclose(md.C_m, C_m, rtol=1e-9, err_msg="mean mesh stiffness")
    assert_allclose(md.frequencies_hz[1:], freqs[1:], rtol=1e-9)
    assert abs(md.frequencies_hz[0]) < 1e-2
    assert md.mesh_mode == j == 3
    assert_allclose(freqs[1:], [79.0, 212.0, 2334.0], atol=0.6, err_msg="MODEL.md 13 values")
    assert_allclose(md.f_n, freqs[j], rtol=1e-9)
    f_mesh = md.w_op * p.z1 / (2 * np.pi)
    assert_allclose(f_mesh, 326.6667, rtol=1e-5)


# --- (iii) energy ------------------------------------------------------------------------

def test_energy_conserved_without_dissipation():
    """g = 0, e = 0, no motor, load, damping or friction, with backlash (contact opens and
    closes): total energy constant to 1e-6 over 100 mesh periods, and so is the vibration
    energy alone (total minus the rigid-body rotation, whose momentum is conserved)."""
    p = gearcore.GearboxParams(g=0.0, e1_um=0.0, C_s=0.0, C_h=0.0, mu=0.0)
    d = S.derived(p)
    l = p.l_um * 1e-6
    z0 = rotating_start(p, d["w_op"], x0=l + 20e-6, q1=2e-3, q3=2e-4)
    t_out = np.arange(100 * 64 + 1) * d["T"] / 64
    Y, out = free_run(p, z0, t_out)
    E = energy(p, Y, p.C, l)
    E_vib = E - rigid_energy(p, Y)
    drift = np.max(np.abs(E - E[0])) / E[0]
    drift_vib = np.max(np.abs(E_vib - E_vib[0])) / E_vib[0]
    assert (out[:, O_F] == 0).any() and (out[:, O_F] != 0).any(), "contact should open and close"
    assert drift <= 1e-6, f"relative energy drift {drift:.2e} (E0 = {E[0]:.6g} J)"
    assert drift_vib <= 3e-5, f"vibration energy drift {drift_vib:.2e} (E_vib0 = {E_vib[0]:.6g} J)"


def test_energy_lost_equals_dissipation():
    """With C_s, C_h and mu on (g = 0, e = 0, l = 0 so the mesh stays loaded, no motor or load):
    E(0) - E(t) equals the integral of C_s*(w1 - w2)^2 + C_h*x'^2 (in contact) - friction power,
    the friction power M_tz1*w2 - M_tz2*w3 taken from the equations of motion, and also
    computed here from MODEL.md 7 (both pairs, load shared by stiffness)."""
    p = gearcore.GearboxParams(g=0.0, e1_um=0.0, l_um=0.0)
    v = p.to_dict()
    d = S.derived(p)
    r1, r2 = d["r1"], d["r2"]
    z0 = rotating_start(p, d["w_op"], x0=20e-6, q1=5e-3, q3=5e-4)
    n_per = 2048
    n_mesh = 50
    t_out = np.arange(n_mesh * n_per + 1) * d["T"] / n_per
    Y, out = free_run(p, z0, t_out)
    E = energy(p, Y, p.C, 0.0)
    w1, w2, w3 = Y[:, Z_W1], Y[:, Z_W2], Y[:, Z_W3]
    F, F_t, M1, M_h, M2 = (out[:, k] for k in (O_F, O_FT, O_M1, O_MH, O_M2))
    xdot = r1 * w2 - r2 * w3
    # friction moments from the equations of motion (MODEL.md 2)
    M_tz1 = v["I_1p"] * out[:, O_DW2] - (M1 + M_h) + r1 * (F + F_t)
    M_tz2 = r2 * (F + F_t) - M2 - v["I_2p"] * out[:, O_DW3]
    P_fric_eom = M_tz1 * w2 - M_tz2 * w3
    # friction power from MODEL.md 7, written in the oracle
    m = om.model_constants(v)
    P_fric = np.array([om.friction_power(F[k], out[k, O_TAU], int(out[k, O_TOOTH]), w2[k], w3[k], m)
                       for k in range(len(t_out))])
    scale = np.max(np.abs(P_fric))
    assert scale > 0.0
    assert np.max(np.abs(P_fric_eom - P_fric)) <= 1e-6 * scale, (
        f"friction power: EOM vs MODEL.md 7 differ by {np.max(np.abs(P_fric_eom - P_fric)):.3e} W "
        f"(max {scale:.3e} W)")
    assert np.all(P_fric <= 0.0), "friction must dissipate"
    diss = v["C_s"] * (w1 - w2) ** 2 + v["C_h"] * xdot ** 2 * (F != 0.0) - P_fric
    lost = E[0] - E[-1]
    integrated = simpson(diss, x=t_out)
    parts = {"coupling": simpson(v["C_s"] * (w1 - w2) ** 2, x=t_out),
             "mesh damping": simpson(v["C_h"] * xdot ** 2 * (F != 0.0), x=t_out),
             "friction": simpson(-P_fric, x=t_out)}
    assert all(val > 1e-3 * integrated for val in parts.values()), f"every term should act: {parts}"
    assert abs(lost - integrated) <= 1e-4 * integrated, (
        f"energy lost {lost:.9g} J vs integrated dissipation {integrated:.9g} J "
        f"(rel. {abs(lost - integrated) / integrated:.2e}); parts {parts}")


# --- (iv) no force inside the clearance --------------------------------------------------

def _check_clearance(p, scenario, Y, out, min_free=50):
    m = om.model_constants(p.to_dict(), scenario)
    tau, tooth = out[:, O_TAU], out[:, O_TOOTH].astype(int)
    Er = np.array([om.error(tau[k], tooth[k], m) for k in range(len(tau))])
    gap = Y[:, Z_X] + Er
    inside = np.abs(gap) < m.l * (1 - 1e-9)
    F, F_t = out[:, O_F], out[:, O_FT]
    assert inside.sum() >= min_free, f"only {inside.sum()} samples inside the clearance"
    assert np.all(F[inside] == 0.0), f"F != 0 at {np.sum(F[inside] != 0.0)} samples inside the clearance"
    assert np.all(F_t[inside] == 0.0), f"F_t != 0 at {np.sum(F_t[inside] != 0.0)} samples inside the clearance"
    outside = np.abs(gap) > m.l * (1 + 1e-6)
    assert outside.sum() >= min_free
    assert np.all(np.sign(F[outside]) == np.sign(gap[outside])), "force on the wrong flank"
    # Eq. 4 in contact: F = Csz*(|x + Er| - l)*sign
    csz = np.array([om.stiffness(tau[k], tooth[k], m)[0] for k in np.nonzero(outside)[0]])
    expected = csz * (gap[outside] - np.sign(gap[outside]) * m.l)
    assert_allclose(F[outside], expected, rtol=1e-6, atol=1e-9 * np.max(np.abs(expected)),
                    err_msg="Eq. 4 in contact")
    # the mesh damping in contact: F_t = C_h*(r1*w2 - r2*w3)
    xdot = m.r1 * Y[:, Z_W2] - m.r2 * Y[:, Z_W3]
    assert_allclose(F_t[outside], m.C_h * xdot[outside], rtol=1e-9,
                    atol=1e-9 * np.max(np.abs(m.C_h * xdot)), err_msg="F_t in contact")
    return inside.sum()


def test_force_zero_inside_clearance_free_rattle():
    """Teeth released inside the clearance with a relative speed: they rattle across it."""
    p = gearcore.GearboxParams(e1_um=10.0, a_e=0.3)
    d = S.derived(p)
    z0 = rotating_start(p, d["w_op"], x0=0.0)
    z0[Z_W2] += 1.0                                    # 0.075 m/s towards the drive flank
    t_out = np.arange(40 * 512) * d["T"] / 512
    Y, out = free_run(p, z0, t_out)
    _check_clearance(p, "steady", Y, out)


def test_force_zero_inside_clearance_full_runup_chaari2012():
    """The full scenario from rest (chaari2012, short periods): backlash rattle in run-up/free."""
    p = gearcore.preset("chaari2012", t_runup=0.1, t_free=0.02, t_ramp=0.03, t_const=0.03)
    m = om.model_constants(p.to_dict(), "full")
    t_out = om.sample_times(m)
    Y, out = free_run(p, np.zeros(8), t_out, rtol=1e-6, scenario="full", motor=True, load=True)
    _check_clearance(p, "full", Y, out)


def test_no_force_and_no_damping_in_broken_tooth_zone():
    """A broken tooth (f = 0) leaves no stiffness in its single-contact zone: there F = 0 and,
    since damping acts only while F != 0, F_t = 0, whether or not the flanks overlap (MODEL.md 4, 8)."""
    p = gearcore.GearboxParams(faults=[{"kind": "broken", "tooth": 5}])
    r = gearcore.simulate(p, scenario="steady")
    zone = (r.tooth == 5) & (r.tau >= p.b_k + 1e-6) & (r.tau <= p.c_k - 1e-6)
    assert zone.sum() > 100, f"only {zone.sum()} samples in the zone"
    assert np.all(r.F[zone] == 0.0), f"F != 0 at {np.sum(r.F[zone] != 0)} samples in the zone"
    assert np.all(r.F_t[zone] == 0.0), f"F_t != 0 at {np.sum(r.F_t[zone] != 0)} samples in the zone"
    rest = ~zone & (r.F != 0.0)
    assert_allclose(r.F_t[rest], -p.C_h * r.Dv[rest], rtol=1e-9, atol=1e-6,
                    err_msg="F_t = C_h*(r1*w2 - r2*w3) in contact")


# --- (v) reproducibility -----------------------------------------------------------------

def test_same_seed_identical_results():
    a = gearcore.simulate(scenario="steady", r=0.4, seed=11, show_mesh=20)
    b = gearcore.simulate(scenario="steady", r=0.4, seed=11, show_mesh=20)
    for name in gearcore.SIGNALS:
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name
    assert a.meta["tooth_errors_um"] == b.meta["tooth_errors_um"]


def test_other_seed_different_tooth_errors():
    a = gearcore.simulate(scenario="steady", r=0.4, seed=11, show_mesh=20)
    b = gearcore.simulate(scenario="steady", r=0.4, seed=12, show_mesh=20)
    ea, eb = np.asarray(a.meta["tooth_errors_um"]), np.asarray(b.meta["tooth_errors_um"])
    assert not np.array_equal(ea, eb), "other seed, same tooth errors"
    assert np.max(np.abs(a.Kd - b.Kd)) > 1e-3, "other tooth errors, same Kd"
    for seed, e in ((11, ea), (12, eb)):   # Eq. 1 with numpy.random.default_rng(seed).random(z1)
        l_i = np.random.default_rng(seed).random(20)
        assert_allclose(e, (1 - 0.4 * (1 - l_i)) * 10.0, rtol=1e-12, err_msg=f"seed {seed}")


# --- (vi) chaari2012 natural frequencies ---------------------------------------------------

def test_chaari2012_natural_frequencies_constant_stiffness():
    """MODEL.md 13: with g = 0 and C = 1.5e8 N/m the rig has 0, 694, 1755 and 4854 Hz."""
    p = gearcore.preset("chaari2012", g=0.0, C=1.5e8)
    md = gearcore.modes(p)
    assert_allclose(md.frequencies_hz, [0.0, 694.0, 1755.0, 4854.0], atol=0.5,
                    err_msg="gearcore.modes")
    freqs, j = eigen(p, 1.5e8)
    assert_allclose(freqs, [0.0, 694.0, 1755.0, 4854.0], atol=0.5, err_msg="eigen analysis here")
    assert md.mesh_mode == j
