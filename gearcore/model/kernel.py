"""The compiled core: right-hand side (paper Eq. 2-3) and a Dormand-Prince 5(4) integrator.

Small and pure: arrays in, arrays out, no Python objects.  Everything around it
(parameter packing, scenarios, results) is ordinary Python in `simulate`.

Integrated state
----------------
The pinion angle grows to hundreds of radians while the mesh deflection that
makes the force is tens of micrometres.  Integrating phi1..phi4 directly would
let a relative tolerance on the angles become newtons of force error, so the
kernel integrates

    z = [phi2, q1 = phi1 - phi2, x = r1*phi2 - r2*phi3, q3 = phi3 - phi4,
         w2, s1 = w1 - w2, v = r1*w2 - r2*w3, s3 = w3 - w4]

a linear change of variables of docs/model.md 2's y: the shaft twists, the mesh
displacement x and their rates are integrated as themselves, and phi2 (needed
only for the mesh position tau) gets an absolute tolerance.  The rates matter as
much as the displacements: the mesh velocity v makes the damping force C_h*v and
is -Dv, the twist rate s1 makes the coupling moment C_s*s1, and each is a small
difference of two speeds near w_op.  Integrating w1..w4 instead, a relative
tolerance on the speeds would be an absolute error of rtol*w_op*r in v, which
for a soft or heavily damped mesh is a large part of Dv's and Da's range.

`run_kernel` (in `simulate`) takes and returns the states in the plainer layout
[phi2, q1, x, q3, w1, w2, w3, w4] (`to_internal`, `to_public`).

Packed parameters
-----------------
``p`` is a float64 array indexed by the ``P_*`` constants below; ``e`` (tooth
errors [m]), ``f`` (tooth stiffness factors [-]) and ``pits`` (rows of tooth,
depth [m], start, end) are arrays over the pinion teeth.
"""

import math

import numpy as np
from numba import njit

from .friction import friction_moments
from .mesh import backlash_force, load_sharing, mesh_position, shared_stiffness, tooth_error
from .motor import kloss_torque
from .scenarios import load_torque

(P_Z1, P_R1, P_R2, P_TANA, P_PB, P_IS, P_I1, P_I2, P_IM, P_K1, P_K2, P_CS, P_C, P_G,
 P_AK, P_BK, P_CK, P_CH, P_L, P_MU, P_VEPS, P_PP, P_AE, P_W0, P_SB, P_MB, P_MODE,
 P_T1, P_T2, P_T3, P_MI, P_MRN, P_INV_IS, P_INV_I1, P_INV_I2, P_INV_IM, P_INV_R2) = range(37)
N_P = 37
N_STATE = 8

STATUS_OK = 0
STATUS_NONFINITE = 1
STATUS_STEP_BUDGET = 2
STATUS_STEP_TOO_SMALL = 3
STATUS_PAUSE = 4  # not an error: the call's share of steps is done (time to check the clock)

# Dormand-Prince 5(4) (Dormand & Prince 1980; Hairer, Norsett & Wanner, Solving ODE I, II.5)
A21 = 1 / 5
A31, A32 = 3 / 40, 9 / 40
A41, A42, A43 = 44 / 45, -56 / 15, 32 / 9
A51, A52, A53, A54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
A61, A62, A63, A64, A65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
B1, B3, B4, B5, B6 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84
C2, C3, C4, C5 = 1 / 5, 3 / 10, 4 / 5, 8 / 9
E1, E3, E4, E5, E6, E7 = 71 / 57600, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40
# Continuous extension of order 4 (Hairer's dopri5 "contd5")
D1 = -12715105075 / 11282082432
D3 = 87487479700 / 32700410799
D4 = -10690763975 / 1880347072
D5 = 701980252875 / 199316789632
D6 = -1453857185 / 822651844
D7 = 69997945 / 29380423


#: Floating-point liberties of the compiled code: reciprocals for divisions and fused
#: multiply-adds only (no assumptions about NaN or infinity, which the solver checks for).
FAST = {"arcp", "contract"}

LOG_1E4 = math.log(1e-4)

FREE = 2  # contact mode: decided by the state (Eq. 4); 1, 0, -1 hold one contact state


@njit(cache=True, error_model="numpy", fastmath=FAST, inline="always")
def forces_in_segment(t, z, p, e, f, pits, pom_cap, cmode):
    """All moments and forces at state z (paper Eq. 2-4; docs/model.md 2, 4, 7, 9, 10).

    ``pom_cap`` and ``cmode`` hold the right-hand side on one smooth piece while a step
    is aimed at a kink or a contact change: the mesh position is taken as at most
    ``pom_cap`` mesh periods, and the contact as ``cmode`` (+1 drive side, 0 open, -1
    back side; FREE decides from the state).  With ``pom_cap = inf`` and
    ``cmode = FREE`` this is the model itself.

    Returns
    -------
    tuple
        (F, F_t, M1, M_h, M2, M_s, M_r, M_tz1, M_tz2, tau, i): elastic and damping
        mesh force [N], shaft, coupling, motor, load and friction moments [N m],
        mesh position [-] and tooth pair [-].
    """
    z1 = int(p[P_Z1])
    r1 = p[P_R1]
    r2 = p[P_R2]
    phi2 = z[0]
    x = z[2]
    w2 = z[4]
    s1 = z[5]
    v = z[6]
    w1 = w2 + s1
    w3 = (r1 * w2 - v) * p[P_INV_R2]
    w4 = w3 - z[7]
    if pom_cap != math.inf:
        rad_per_mesh = 2.0 * math.pi / z1
        if phi2 > pom_cap * rad_per_mesh:
            phi2 = pom_cap * rad_per_mesh
    tau, i = mesh_position(phi2, z1)
    h, sigma, j, leaving = load_sharing(tau, i, z1, p[P_AK], p[P_BK], p[P_CK], f)
    Csz = shared_stiffness(p[P_C], p[P_G], h, sigma, f[i], f[j])
    Er = tooth_error(tau, i, e, p[P_AE], pits)
    if cmode == FREE:
        F = backlash_force(x, p[P_L], Er, Csz)
    elif cmode == 1:
        F = Csz * (x - p[P_L] + Er)
    elif cmode == -1:
        F = Csz * (x + p[P_L] + Er)
    else:
        F = 0.0
    F_t = p[P_CH] * v if F != 0.0 else 0.0
    M1 = p[P_K1] * z[1]
    M_h = p[P_CS] * s1
    M2 = p[P_K2] * z[3]
    M_s = kloss_torque(w1, p[P_W0], p[P_SB], p[P_MB])
    M_r = load_torque(t, w4, int(p[P_MODE]), p[P_T1], p[P_T2], p[P_T3], p[P_MI], p[P_MRN])
    M_tz1, M_tz2 = friction_moments(F, tau, i, j, leaving, sigma, f, w2, w3, r1, r2,
                                    p[P_TANA], p[P_PB], p[P_PP], p[P_MU], p[P_VEPS])
    return F, F_t, M1, M_h, M2, M_s, M_r, M_tz1, M_tz2, tau, i


@njit(cache=True, error_model="numpy", fastmath=FAST, inline="always")
def forces(t, z, p, e, f, pits):
    """All moments and forces at state z (paper Eq. 2-4); see `forces_in_segment`."""
    return forces_in_segment(t, z, p, e, f, pits, math.inf, FREE)


@njit(cache=True, error_model="numpy", fastmath=FAST, inline="always")
def contact_state(phi2, x, p, e, pits):
    """+1 drive-side contact, -1 back-side contact, 0 inside the clearance (paper Eq. 4)."""
    tau, i = mesh_position(phi2, int(p[P_Z1]))
    g = x + tooth_error(tau, i, e, p[P_AE], pits)
    if g - p[P_L] > 0.0:
        return 1
    if g + p[P_L] < 0.0:
        return -1
    return 0


@njit(cache=True, error_model="numpy", fastmath=FAST, inline="always")
def contact_bounds(p, e, pits):
    """Mesh deflections beyond which the contact state is the same at every mesh position.

    The error ``Er = e_i*shape - pit depth`` (`tooth_error`, shape in [0, 1]) lies in
    [lo, hi] = [min(0, min e) - sum|depth|, max(0, max e) + sum|depth|], so Eq. 4's
    drive-side contact holds wherever ``x > l - lo`` and the back-side contact wherever
    ``x < -l - hi`` (both widened by 1e-9 of their scale for rounding).  Between the
    two, `contact_state` decides.

    Returns
    -------
    x_drive, x_back : float
        Above x_drive: +1 (drive side); below x_back: -1 (back side). [m]
    """
    lo = 0.0
    hi = 0.0
    for k in range(e.shape[0]):
        lo = min(lo, e[k])
        hi = max(hi, e[k])
    for k in range(pits.shape[0]):
        lo -= abs(pits[k, 1])
        hi += abs(pits[k, 1])
    l = p[P_L]
    margin = 1e-9 * (l + hi - lo) + 1e-300
    return l - lo + margin, -l - hi - margin


@njit(cache=True, error_model="numpy", fastmath=FAST, inline="always")
def _contact(phi2, x, p, e, pits, x_drive, x_back):
    """`contact_state`, without evaluating the mesh where x alone decides (`contact_bounds`)."""
    if x > x_drive:
        return 1
    if x < x_back:
        return -1
    return contact_state(phi2, x, p, e, pits)


@njit(cache=True, error_model="numpy", fastmath=FAST, inline="always")
def _dense(m, th, h, z, y5, k1, k3, k4, k5, k6, k7):
    """Component m of the order-4 continuous extension at fraction th of the step."""
    r2 = y5[m] - z[m]
    r3 = h * k1[m] - r2
    r4 = r2 - h * k7[m] - r3
    r5 = h * (D1 * k1[m] + D3 * k3[m] + D4 * k4[m] + D5 * k5[m] + D6 * k6[m] + D7 * k7[m])
    return z[m] + th * (r2 + (1.0 - th) * (r3 + th * (r4 + (1.0 - th) * r5)))


@njit(cache=True, error_model="numpy", fastmath=FAST, inline="always")
def motion(z, p, F, F_t, M1, M_h, M2, M_s, M_r, M_tz1, M_tz2, dz):
    """Equations of motion (paper Eq. 2-3; docs/model.md 2) for given forces; writes dz.

    Returns the angular accelerations (dw1/dt, dw2/dt, dw3/dt, dw4/dt).
    """
    r1 = p[P_R1]
    r2 = p[P_R2]
    # (the inverse inertias are packed: multiplications, not divisions, on the hot path)
    a1 = (M_s - (M1 + M_h)) * p[P_INV_IS]
    a2 = (M1 + M_h - r1 * (F + F_t) + M_tz1) * p[P_INV_I1]
    a3 = (r2 * (F + F_t) - M2 - M_tz2) * p[P_INV_I2]
    a4 = (M2 - M_r) * p[P_INV_IM]
    dz[0] = z[4]
    dz[1] = z[5]
    dz[2] = z[6]
    dz[3] = z[7]
    dz[4] = a2
    dz[5] = a1 - a2
    dz[6] = r1 * a2 - r2 * a3
    dz[7] = a3 - a4
    return a1, a2, a3, a4


@njit(cache=True, error_model="numpy", fastmath=FAST, inline="always")
def _rhs_in_segment(t, z, p, e, f, pits, dz, pom_cap, cmode):
    # inlined where the integrator calls it: a compiled call passing arrays costs more
    # than the right-hand side itself (the arrays' reference counts change on each call)
    F, F_t, M1, M_h, M2, M_s, M_r, M_tz1, M_tz2, tau, i = forces_in_segment(
        t, z, p, e, f, pits, pom_cap, cmode)
    motion(z, p, F, F_t, M1, M_h, M2, M_s, M_r, M_tz1, M_tz2, dz)


@njit(cache=True, error_model="numpy", fastmath=FAST, nogil=True)
def rhs_in_segment(t, z, p, e, f, pits, dz, pom_cap, cmode):
    """Equations of motion (paper Eq. 2-3; docs/model.md 2) in the integrated variables; writes dz.

    ``pom_cap`` and ``cmode`` as in `forces_in_segment`.
    """
    _rhs_in_segment(t, z, p, e, f, pits, dz, pom_cap, cmode)


@njit(cache=True, error_model="numpy", fastmath=FAST, nogil=True)
def rhs(t, z, p, e, f, pits, dz):
    """Equations of motion (paper Eq. 2-3; docs/model.md 2) in the integrated variables; writes dz."""
    _rhs_in_segment(t, z, p, e, f, pits, dz, math.inf, FREE)


@njit(cache=True, error_model="numpy", fastmath=FAST, nogil=True)
def integrate(t, z, h, k1, t_out, i_out, i_stop, Y, p, e, f, pits, brk, rtol, atol, h_max,
              max_steps, pause_steps, stats, span):
    """Advance z with adaptive Dormand-Prince 5(4) until samples i_out..i_stop-1 are written.

    The right-hand side is smooth but for kinks and jumps at fixed mesh positions
    (``brk``) and at contact changes.  A step that straddles one is inaccurate whatever
    its error estimate says, so steps end on them: a step heading past the next mesh
    kink is aimed at it (phi2 predicted from w2 and dw2/dt, then corrected by the
    secant through the step taken) and evaluated on its own smooth piece
    (`rhs_in_segment`).  Every step is run with the contact state it starts in held
    (Eq. 4's branch and the damping force's switch), so it is smooth even if the
    teeth part or strike inside it; if the state at its end or at a quarter point
    differs, the change is found by bisection on the step's own dense output and the
    step redone to end a hair past it.  After a kink or a contact change the next
    step starts with a fresh derivative on the far side.

    Parameters
    ----------
    t : float
        Current time. [s]
    z : ndarray (8,)
        Current state, updated in place.
    h : float
        Proposed step. [s]
    k1 : ndarray (8,)
        dz/dt at (t, z) (first-same-as-last), updated in place.
    t_out : ndarray
        Sample times, increasing. [s]
    i_out, i_stop : int
        First sample still to write and one past the last of this call.
    Y : ndarray (n, 8)
        Sample states z, written by dense output.
    p, e, f, pits : ndarray
        Packed model (see module doc).
    brk : ndarray
        Sorted positions in [0, 1) inside the mesh period where the right-hand
        side has a kink or a jump (stiffness ramps, error maximum, tooth change,
        pit edges).
    rtol : float
        Relative tolerance (not applied to phi2; see ``span``). [-]
    atol : ndarray (8,)
        Absolute tolerance per state (phi2's only tolerance; a floor for the others).
    h_max : float
        Largest step. [s]
    max_steps : int
        Budget of steps for the whole run (accepted + rejected).
    pause_steps : int
        Return STATUS_PAUSE once the step count reaches this (so the caller can check
        the wall clock and progress even when samples come slowly).
    stats : ndarray (3,) int64
        Accepted steps, rejected steps, RHS evaluations; accumulated.
    span : ndarray (3, 8)
        Rows 0 and 1: smallest and largest value of each state so far in the run,
        updated in place.  Row 2: 1 where a state's error is held to rtol of the range
        it has spanned (the outputs are judged against their range, and a rate swings
        about zero), 0 where to rtol of its size.

    Returns
    -------
    status : int
        STATUS_OK or the reason the run stopped.
    t, h : float
        Time reached and the next proposed step. [s]
    i_out : int
        First sample not yet written.
    """
    n = N_STATE
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    k5 = np.empty(n)
    k6 = np.empty(n)
    k7 = np.empty(n)
    yt = np.empty(n)
    y5 = np.empty(n)
    dz = np.empty(n)
    rejected_last = False
    log_err_old = math.log(1e-4)  # log of the last accepted step's error (at least 1e-4)
    z1 = p[P_Z1]
    rad_per_mesh = 2.0 * math.pi / z1
    nb = brk.shape[0]
    # a step aimed at a mesh kink must end past it by 1e-9 to 1e-9 + win mesh periods
    # (the piece beyond it is run on the kink's near side: win scales with rtol)
    win = max(2e-9, 0.1 * rtol)
    aim = 1e-9 + 0.5 * win
    # the step being aimed at a mesh kink (pom_kink, in mesh periods) or a contact change
    aiming = 0          # > 0: re-aiming the same step at the kink (tries so far)
    clipped = False     # this step ends on a mesh kink
    pom_kink = math.inf
    h_prop = h          # the controller's step before aiming
    cmode = FREE        # the contact held through the step: the one at its start
    ev_redo = False     # this step is being shortened to end on a contact change
    event_tries = 0
    x_drive, x_back = contact_bounds(p, e, pits)
    while i_out < i_stop:
        if stats[0] + stats[1] >= max_steps:
            return STATUS_STEP_BUDGET, t, h, i_out
        if stats[0] + stats[1] >= pause_steps:
            return STATUS_PAUSE, t, h, i_out
        if h > h_max:
            h = h_max
        if h < 1e-14 * max(abs(t), 1e-3):
            return STATUS_STEP_TOO_SMALL, t, h, i_out
        w2 = z[4]
        if aiming == 0 and not ev_redo:
            # each step runs on one side of the contact: the one at its start (a change
            # inside the step is found from its dense output and the step cut there)
            cmode = _contact(z[0], z[2], p, e, pits, x_drive, x_back)
            h_prop = h
            clipped = False
            pom_kink = math.inf
            if nb > 0 and w2 > 0.0:
                pom = z[0] / rad_per_mesh
                base = math.floor(pom)
                tau = pom - base
                nxt = brk[0] + 1.0
                for m in range(nb):
                    if brk[m] > tau + 1e-6:
                        nxt = brk[m]
                        break
                dphi = (nxt - tau + aim) * rad_per_mesh
                if dphi < (w2 + 0.5 * abs(k1[4]) * h) * h:
                    acc = k1[4]
                    disc = w2 * w2 + 2.0 * acc * dphi
                    if acc != 0.0 and disc > 0.0:
                        dt_b = 2.0 * dphi / (w2 + math.sqrt(disc))
                    else:
                        dt_b = dphi / w2
                    if dt_b < h:
                        h = dt_b
                        clipped = True
                        pom_kink = base + nxt
        cap = pom_kink - 1e-9 if clipped else math.inf
        # stages 2 to 7 (the 7th at the new state y5, first-same-as-last), with one
        # evaluation of the right-hand side in the loop: the model is inlined once, not
        # six times, and the step's code stays small
        reaim = False
        for s in range(6):
            if s == 0:
                c = C2
                for m in range(n):
                    yt[m] = z[m] + h * A21 * k1[m]
            elif s == 1:
                c = C3
                for m in range(n):
                    yt[m] = z[m] + h * (A31 * k1[m] + A32 * k2[m])
            elif s == 2:
                c = C4
                for m in range(n):
                    yt[m] = z[m] + h * (A41 * k1[m] + A42 * k2[m] + A43 * k3[m])
            elif s == 3:
                c = C5
                for m in range(n):
                    yt[m] = z[m] + h * (A51 * k1[m] + A52 * k2[m] + A53 * k3[m] + A54 * k4[m])
            elif s == 4:
                c = 1.0
                for m in range(n):
                    yt[m] = z[m] + h * (A61 * k1[m] + A62 * k2[m] + A63 * k3[m] + A64 * k4[m]
                                        + A65 * k5[m])
            else:
                c = 1.0
                for m in range(n):
                    y5[m] = z[m] + h * (B1 * k1[m] + B3 * k3[m] + B4 * k4[m] + B5 * k5[m]
                                        + B6 * k6[m])
                stats[2] += 5
                if clipped and aiming < 4 and math.isfinite(y5[0]) and y5[0] > z[0]:
                    # aimed 1e-9..1e-9 + win of a mesh period past the kink: if the step
                    # missed that window, re-aim with the secant through the step just taken
                    over = y5[0] / rad_per_mesh - pom_kink
                    if not 1e-9 <= over <= 1e-9 + win:
                        h *= ((pom_kink + aim - z[0] / rad_per_mesh)
                              / ((y5[0] - z[0]) / rad_per_mesh))
                        aiming += 1
                        stats[1] += 1
                        reaim = True
                        break
                aiming = 0
                for m in range(n):
                    yt[m] = y5[m]
            _rhs_in_segment(t + c * h, yt, p, e, f, pits, dz, cap, cmode)
            if s == 0:
                for m in range(n):
                    k2[m] = dz[m]
            elif s == 1:
                for m in range(n):
                    k3[m] = dz[m]
            elif s == 2:
                for m in range(n):
                    k4[m] = dz[m]
            elif s == 3:
                for m in range(n):
                    k5[m] = dz[m]
            elif s == 4:
                for m in range(n):
                    k6[m] = dz[m]
            else:
                for m in range(n):
                    k7[m] = dz[m]
        if reaim:
            continue
        stats[2] += 1
        err = 0.0
        finite = True
        for m in range(n):
            em = h * (E1 * k1[m] + E3 * k3[m] + E4 * k4[m] + E5 * k5[m] + E6 * k6[m]
                      + E7 * k7[m])
            sc = atol[m]
            if span[2, m] > 0.0:
                sc += rtol * (span[1, m] - span[0, m])
            elif m != 0:
                sc += rtol * max(abs(z[m]), abs(y5[m]))
            q = em / sc
            err += q * q
            if not math.isfinite(y5[m]) or not math.isfinite(k7[m]):
                finite = False
        err = math.sqrt(err / n)
        if not finite:
            ev_redo = False
            if h > 1e-9 * h_max:
                h *= 0.25
                stats[1] += 1
                rejected_last = True
                continue
            return STATUS_NONFINITE, t, h, i_out
        if err <= 1.0:
            # did the contact change inside the step?  Then redo it to end there.
            # (checked at quarter steps too, so that a brief opening inside one step is seen)
            c0 = cmode
            lo = 0.0
            hi = 1.0
            c1 = c0
            for q in range(1, 5):
                th = 0.25 * q
                if q == 4:
                    c1 = _contact(y5[0], y5[2], p, e, pits, x_drive, x_back)
                else:
                    xq = _dense(2, th, h, z, y5, k1, k3, k4, k5, k6, k7)
                    if xq > x_drive:
                        c1 = 1
                    elif xq < x_back:
                        c1 = -1
                    else:
                        c1 = contact_state(_dense(0, th, h, z, y5, k1, k3, k4, k5, k6, k7), xq,
                                           p, e, pits)
                if c1 != c0:
                    hi = th
                    break
                lo = th
            if c1 != c0 and event_tries < 4:
                for _ in range(50):
                    mid = 0.5 * (lo + hi)
                    cm = contact_state(_dense(0, mid, h, z, y5, k1, k3, k4, k5, k6, k7),
                                       _dense(2, mid, h, z, y5, k1, k3, k4, k5, k6, k7),
                                       p, e, pits)
                    if cm == c0:
                        lo = mid
                    else:
                        hi = mid
                if hi < 1.0 - 1e-7:
                    # end the step a hair past the change (at least 1e-9 of the largest
                    # step: a change right at the start is passed in the old contact state)
                    h = max(h * hi * (1.0 + 1e-9), 1e-9 * h_max, 4e-14 * max(abs(t), 1e-3))
                    if not ev_redo:
                        h_prop = max(h_prop, h)
                    ev_redo = True
                    clipped = False
                    pom_kink = math.inf
                    event_tries += 1
                    stats[1] += 1
                    continue
        if err <= 1.0:
            t_new = t + h
            # dense output for every sample inside (t, t_new]
            while i_out < i_stop and t_out[i_out] <= t_new:
                th = (t_out[i_out] - t) / h
                for m in range(n):
                    Y[i_out, m] = _dense(m, th, h, z, y5, k1, k3, k4, k5, k6, k7)
                i_out += 1
            for m in range(n):
                z[m] = y5[m]
                if y5[m] < span[0, m]:
                    span[0, m] = y5[m]
                elif y5[m] > span[1, m]:
                    span[1, m] = y5[m]
            if clipped or ev_redo or c1 != cmode:
                # the step ended on a kink or a contact change: the derivative on the
                # far side is a new one
                rhs_in_segment(t_new, z, p, e, f, pits, k1, math.inf, FREE)  # (rare: a call)
                stats[2] += 1
            else:
                for m in range(n):
                    k1[m] = k7[m]
            t = t_new
            stats[0] += 1
            # 0.9 * err**-0.17 * err_old**0.04, by one log and one exp instead of two powers
            log_err = math.log(max(err, 1e-10))
            fac = 0.9 * math.exp(-0.17 * log_err + 0.04 * log_err_old)
            log_err_old = max(log_err, LOG_1E4)
            if rejected_last:
                fac = min(fac, 1.0)
            fac = min(max(fac, 0.2), 5.0)
            if clipped and fac >= 1.0:
                h = h_prop
            else:
                h *= fac
            rejected_last = False
            ev_redo = False
            event_tries = 0
            clipped = False
        else:
            stats[1] += 1
            h *= max(0.9 * err ** -0.17, 0.1)
            rejected_last = True
            aiming = 0
    return STATUS_OK, t, h, i_out


@njit(cache=True, error_model="numpy", fastmath=FAST, nogil=True)
def sample_outputs(t_out, Y, p, e, f, pits, out):
    """Forces and accelerations at each sample, from the equations of motion (docs/model.md 11).

    ``Y`` holds the integrated states z (the kernel's own layout).

    Writes ``out[k] = (F, F_t, M1, M_h, M2, dw2/dt, dw3/dt, tau, tooth)``.
    """
    dz = np.empty(N_STATE)
    for k in range(t_out.shape[0]):
        z = Y[k]
        F, F_t, M1, M_h, M2, M_s, M_r, M_tz1, M_tz2, tau, i = forces(t_out[k], z, p, e, f, pits)
        # the accelerations from the same forces (one evaluation of the model per sample)
        a1, a2, a3, a4 = motion(z, p, F, F_t, M1, M_h, M2, M_s, M_r, M_tz1, M_tz2, dz)
        out[k, 0] = F
        out[k, 1] = F_t
        out[k, 2] = M1
        out[k, 3] = M_h
        out[k, 4] = M2
        out[k, 5] = a2
        out[k, 6] = a3
        out[k, 7] = tau
        out[k, 8] = i
