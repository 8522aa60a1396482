"""Compiled kernels of the lateral model (plain float64 arrays, module-level, cache=True).

Section 1: layout constants. Section 2: the coupled crowd/lateral-modes integrator.
Section 3: the exact response of one walker to an imposed harmonic deck motion.

Nothing here validates, draws random numbers or calls a jitted function of another
file (Numba's cache checks only the file of the function it compiles).

Coupled integrator (:func:`coupled_run`)
----------------------------------------
State: modal coordinates ``q_i, q_i'`` and each walker's *absolute* lateral CoM
position and velocity ``Y_w = y_w + x_d``, ``Y_w'``. Between foot placements every
stance foot is fixed on the deck at ``x_w`` (shape values ``phi[i, w]``) and laterally
at ``u_w`` relative to it, so the system is linear with constant coefficients::

    Y_w'' = Omega_w^2 z_w,   z_w = Y_w - u_w - sum_i phi[i, w] q_i   (= y_w - u_w)
    M_i (q_i'' + 2 zeta_i omega_i q_i' + omega_i^2 q_i) = -sum_w m_w Omega_w^2 z_w phi[i, w]

(the walker's force on the deck, ``-m Omega^2 (y - u)``, at its stance foot). It is
integrated by classical RK4 on the grid ``t_n = n dt``, each step *split exactly* at
the placement times inside it (known in advance: the sorted event list ``ev_t``), so
that the discrete placements cost no accuracy and the global error is ``O(dt^4)``.

At an event of walker ``w`` with step index ``k`` (placement time ``t0_w + k T_w``):
``k == 0`` is its arrival (it joins the integration at the lane centre on its periodic
rigid-ground orbit, relative to the deck under its first foot); the foot goes to
``x = x0_w + v_w k T_w`` (modulo the span if ``circulate``), or, past the span without
``circulate``, the walker leaves (its state is frozen, ``z = 0``: it no longer acts);
otherwise the new foot is placed by Hof's rule ``u = y + v/Omega + s b`` with
``s = side0_w (-1)^k``, ``y`` the CoM relative to the deck point under the new foot and
``v`` its velocity: relative to the deck, ``Y' - x_d'`` (``xcom_deck = True``: MODEL.md
section 9, the package's default), or the absolute ``Y'`` (``xcom_deck = False``: the
extrapolated centre of mass in the inertial frame, a documented sensitivity; see
docs/lateral.md, "Which velocity").

Walkers are ordered by their arrival: only those in ``[lo, hi)`` (arrived, and not all
of those before them gone) are integrated, in loops over contiguous arrays that vectorise
(``error_model="numpy"``, fastmath reassociation for the modal-load reduction).

With ``energy`` on, the kernel records the pseudo-energy
``H = sum_i (M_i q_i'^2 + K_i q_i^2)/2 + sum_w m_w (Y_w'^2 - Omega_w^2 z_w^2)/2``,
conserved between placements when ``zeta = 0`` (``H`` is the Hamiltonian of the linear
system above), the sum ``J`` of its jumps at events and the work ``D`` done by the modal
damping (integrated with the same RK4), so that ``H(t) - H(0) = J(t) - D(t)``.
"""

import math

import numpy as np
from numba import njit

# ----------------------------------------------------------------------------------
# Section 1: layout
# ----------------------------------------------------------------------------------
SHAPE_SINE, SHAPE_TABLE = 0, 1  # = hsi_crowd.model.bridge.SHAPE_SINE / SHAPE_TABLE
# columns of the walker parameter array P (n_walkers, NP)
P_M, P_OM, P_B, P_T, P_V, P_X0, P_T0, P_SIDE = range(8)
NP = 8
_FM = {"contract", "reassoc"}


# ----------------------------------------------------------------------------------
# Section 2: coupled crowd on lateral modes
# ----------------------------------------------------------------------------------
@njit(cache=True, nogil=True, error_model="numpy")
def _shape(kind, tab, span, i, x):
    """Mode shape i at x (zero off [0, span]): sine, or linear interpolation in tab."""
    if x < 0.0 or x > span:
        return 0.0
    if kind == SHAPE_SINE:
        return math.sin((i + 1) * math.pi * x / span)
    ng = tab.shape[1]
    r = x / span * (ng - 1)
    j = int(r)
    if j >= ng - 1:
        return tab[i, ng - 1]
    f = r - j
    return (1.0 - f) * tab[i, j] + f * tab[i, j + 1]


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FM)
def coupled_run(
    om,
    zeta,
    Mm,
    kind,
    tab,
    span,
    P,
    ev_t,
    ev_w,
    ev_k,
    circulate,
    q,
    qd,
    Y,
    Yd,
    u,
    phi,
    n_started,
    dt,
    n_steps,
    energy,
    rec_q,
    rec_qd,
    rec_n,
    rec_e,
    rec_w,
    xcom_deck,
):
    """Integrate the coupled system from t = 0 over n_steps steps of dt [s].

    In/out state: q, qd (n_modes,) [m, m/s]; Y, Yd, u (n_walkers,) [m, m/s, m];
    phi (n_modes, n_walkers) shape values under the stance feet. Walkers 0 .. n_started-1
    are on their way at t = 0 (their state given); the others arrive at their k = 0
    event, in order of index. P: walker parameters (columns P_*). Events ev_t [s]
    (sorted), ev_w, ev_k. Records at t_n = n dt: rec_q, rec_qd (n_modes, n_steps + 1),
    rec_n (n_steps + 1,) walkers with the stance foot on the deck, and with energy:
    rec_e (3, n_steps + 1) = H, J, D [J]; rec_w (4, n_steps + 1) = Y, Y', u and the
    force on the deck F = -m Omega^2 z of walker 0 (if rec_w has n_steps + 1 columns).
    Returns the number of events processed.
    """
    nm = om.shape[0]
    nw = P.shape[0]
    ne = ev_t.shape[0]
    K = np.empty(nm)
    C = np.empty(nm)
    for i in range(nm):
        K[i] = Mm[i] * om[i] * om[i]
        C[i] = 2.0 * zeta[i] * om[i] * Mm[i]
    m = P[:, P_M].copy()
    Om = P[:, P_OM].copy()
    Om2 = Om * Om
    mOm2 = m * Om2
    Ys = np.empty(nw)
    Yds = np.empty(nw)
    aY = np.empty(nw)
    aYd = np.empty(nw)
    z = np.empty(nw)
    finished = np.zeros(nw, np.bool_)
    on_deck = np.zeros(nw, np.bool_)
    qs = np.empty(nm)
    qds = np.empty(nm)
    aq = np.empty(nm)
    aqd = np.empty(nm)
    load = np.empty(nm)
    lo = 0
    hi = n_started
    n_on = 0
    for w in range(n_started):
        for i in range(nm):
            if phi[i, w] != 0.0:
                on_deck[w] = True
        if on_deck[w]:
            n_on += 1
    J = 0.0
    D = 0.0
    e = 0
    t_cur = 0.0
    rk_w = (1.0, 2.0, 2.0, 1.0)
    rk_a = (0.5, 0.5, 1.0, 0.0)

    for n in range(n_steps + 1):
        # ---- record the state at t_n
        for i in range(nm):
            rec_q[i, n] = q[i]
            rec_qd[i, n] = qd[i]
        rec_n[n] = n_on
        if rec_w.shape[1] == n_steps + 1:
            zz = Y[0] - u[0]
            for i in range(nm):
                zz -= phi[i, 0] * q[i]
            rec_w[0, n] = Y[0]
            rec_w[1, n] = Yd[0]
            rec_w[2, n] = u[0]
            rec_w[3, n] = -mOm2[0] * zz
        if energy:
            H = 0.0
            for i in range(nm):
                H += 0.5 * (Mm[i] * qd[i] * qd[i] + K[i] * q[i] * q[i])
            for w in range(lo, hi):
                zz = Y[w] - u[w]
                for i in range(nm):
                    zz -= phi[i, w] * q[i]
                H += 0.5 * m[w] * (Yd[w] * Yd[w] - Om2[w] * zz * zz)
            rec_e[0, n] = H
            rec_e[1, n] = J
            rec_e[2, n] = D
        if n == n_steps:
            break
        t_end = (n + 1) * dt
        while True:
            # ---- next stop: an event inside the step, or the step's end
            if e < ne and ev_t[e] <= t_end:
                t_tgt = ev_t[e]
            else:
                t_tgt = t_end
            h = t_tgt - t_cur
            if h > 0.0:
                # ---- one RK4 step of length h over walkers lo..hi-1
                for i in range(nm):
                    qs[i] = q[i]
                    qds[i] = qd[i]
                    aq[i] = 0.0
                    aqd[i] = 0.0
                for w in range(lo, hi):
                    Ys[w] = Y[w]
                    Yds[w] = Yd[w]
                    aY[w] = 0.0
                    aYd[w] = 0.0
                aD = 0.0
                for st in range(4):
                    wgt = rk_w[st]
                    a = rk_a[st] * h  # 0 at the last stage: the next-stage state is not used
                    if nm == 1:
                        # one mode: one fused loop (z, modal load, walker stage update)
                        q0 = qs[0]
                        s = 0.0
                        for w in range(lo, hi):
                            zw = Ys[w] - u[w] - phi[0, w] * q0
                            s += mOm2[w] * zw * phi[0, w]
                            acc = Om2[w] * zw
                            aY[w] += wgt * Yds[w]
                            aYd[w] += wgt * acc
                            Ys[w] = Y[w] + a * Yds[w]
                            Yds[w] = Yd[w] + a * acc
                        load[0] = -s
                    else:
                        for w in range(lo, hi):
                            z[w] = Ys[w] - u[w]
                        for i in range(nm):
                            qi = qs[i]
                            for w in range(lo, hi):
                                z[w] -= phi[i, w] * qi
                        for i in range(nm):
                            s = 0.0
                            for w in range(lo, hi):
                                s += mOm2[w] * z[w] * phi[i, w]
                            load[i] = -s
                        for w in range(lo, hi):
                            acc = Om2[w] * z[w]
                            aY[w] += wgt * Yds[w]
                            aYd[w] += wgt * acc
                            Ys[w] = Y[w] + a * Yds[w]
                            Yds[w] = Yd[w] + a * acc
                    pw = 0.0
                    for i in range(nm):
                        acc = (load[i] - C[i] * qds[i] - K[i] * qs[i]) / Mm[i]
                        pw += C[i] * qds[i] * qds[i]
                        aq[i] += wgt * qds[i]
                        aqd[i] += wgt * acc
                        qs_new = q[i] + a * qds[i]
                        qds[i] = qd[i] + a * acc
                        qs[i] = qs_new
                    aD += wgt * pw
                h6 = h / 6.0
                for i in range(nm):
                    q[i] += h6 * aq[i]
                    qd[i] += h6 * aqd[i]
                for w in range(lo, hi):
                    Y[w] += h6 * aY[w]
                    Yd[w] += h6 * aYd[w]
                D += h6 * aD
                t_cur = t_tgt
            if not (e < ne and ev_t[e] <= t_end):
                break
            # ---- the events at t_tgt
            while e < ne and ev_t[e] <= t_tgt:
                w = ev_w[e]
                k = ev_k[e]
                e += 1
                b = P[w, P_B]
                T = P[w, P_T]
                s = P[w, P_SIDE]
                if k % 2 == 1:
                    s = -s
                x = P[w, P_X0] + P[w, P_V] * k * T
                if circulate:
                    x = x - span * math.floor(x / span)
                # energy of walker w before the event
                h_old = 0.0
                if energy and w < hi:
                    zz = Y[w] - u[w]
                    for i in range(nm):
                        zz -= phi[i, w] * q[i]
                    h_old = 0.5 * m[w] * (Yd[w] * Yd[w] - Om2[w] * zz * zz)
                if k == 0:
                    # arrival: joins the integrated range (walkers arrive in index order)
                    hi = w + 1
                    xd = 0.0
                    xdd = 0.0
                    for i in range(nm):
                        ph = _shape(kind, tab, span, i, x)
                        xd += ph * q[i]
                        xdd += ph * qd[i]
                    E = math.exp(Om[w] * T)
                    Y[w] = xd
                    Yd[w] = xdd + s * Om[w] * b * (E - 1.0) * 0.5
                if (not circulate) and x > span:
                    # leaves the deck: frozen with z = 0, no force, no energy
                    if on_deck[w]:
                        n_on -= 1
                    on_deck[w] = False
                    finished[w] = True
                    for i in range(nm):
                        phi[i, w] = 0.0
                    u[w] = Y[w]
                    Yd[w] = 0.0
                    while lo < hi and finished[lo]:
                        lo += 1
                else:
                    xd = 0.0
                    xdd = 0.0
                    anyon = False
                    for i in range(nm):
                        ph = _shape(kind, tab, span, i, x)
                        phi[i, w] = ph
                        if ph != 0.0:
                            anyon = True
                        xd += ph * q[i]
                        xdd += ph * qd[i]
                    if anyon and not on_deck[w]:
                        n_on += 1
                    elif on_deck[w] and not anyon:
                        n_on -= 1
                    on_deck[w] = anyon
                    y = Y[w] - xd
                    yd = Yd[w] - xdd if xcom_deck else Yd[w]
                    u[w] = y + yd / Om[w] + s * b
                if energy:
                    zz = Y[w] - u[w]
                    for i in range(nm):
                        zz -= phi[i, w] * q[i]
                    J += 0.5 * m[w] * (Yd[w] * Yd[w] - Om2[w] * zz * zz) - h_old
            if t_tgt >= t_end:
                break
    return e


# ----------------------------------------------------------------------------------
# Section 3: one walker on a deck moving as x_d = A sin(w t), exactly
# ----------------------------------------------------------------------------------
@njit(cache=True, nogil=True, error_model="numpy", fastmath=set())
def harmonic_response(m, Om, T, b, A, w, ph, side0, n_discard, n_steps, xcom_deck):
    """Exact response of one walker to an imposed deck motion ``x_d = A sin(w t + ph)``.

    Placements at ``t_k = k T`` (k = 0, 1, ...), the first (side ``side0``) at the lane
    centre on the rigid-ground orbit. Within each step the pendulum equation
    ``Y'' = Omega^2 (Y - u - x_d)`` has the closed-form solution
    ``Y = u + B sin(w t + ph) + alpha e^{Omega tau} + beta e^{-Omega tau}``,
    ``B = Omega^2 A / (Omega^2 + w^2)``, and the integrals of ``F x_d'``, ``F x_d''``,
    ``x_d'^2`` and ``x_d''^2`` over the step are evaluated in closed form
    (``F = -m Omega^2 (Y - U)`` the force on the deck). The foot is placed from the
    CoM position relative to the deck and its velocity relative to the deck
    (``xcom_deck``, MODEL.md section 9) or absolute, as in :func:`coupled_run`. Returns the four integrals summed
    over the ``n_steps`` steps after the first ``n_discard``. No discretisation error:
    only rounding.
    """
    Om2 = Om * Om
    B = Om2 * A / (Om2 + w * w)
    E = math.exp(Om * T)
    Y = A * math.sin(ph)  # at the lane centre relative to the deck
    Yd = A * w * math.cos(ph) + side0 * Om * b * (E - 1.0) * 0.5
    s = side0
    r0 = 0.0
    r1 = 0.0
    r2 = 0.0
    r3 = 0.0
    mOm2 = m * Om2
    cT = math.cos(w * T)
    sT = math.sin(w * T)
    # (the step integrals below in real arithmetic: Numba compiles complex products and
    # quotients once per process with the fast-math flags of their first user, so in
    # complex form their last bits depended on what the process had compiled before)
    pr, pi = E * cT - 1.0, E * sT  # e^{(+Om + i w) T} - 1
    mr, mi = cT / E - 1.0, sT / E  # e^{(-Om + i w) T} - 1
    den = Om * Om + w * w  # |+-Om + i w|^2
    for k in range(n_discard + n_steps):
        ta = k * T
        tb = ta + T
        pa = w * ta + ph
        pb = w * tb + ph
        sa = math.sin(pa)
        ca = math.cos(pa)
        sb = math.sin(pb)
        cb = math.cos(pb)
        y = Y - A * sa
        yd = Yd - A * w * ca if xcom_deck else Yd
        u = y + yd / Om + s * b
        P = Y - u - B * sa
        Q = (Yd - B * w * ca) / Om
        al = 0.5 * (P + Q)
        be = 0.5 * (P - Q)
        Y = u + B * sb + al * E + be / E
        Yd = B * w * cb + Om * (al * E - be / E)
        s = -s
        if k < n_discard:
            continue
        # integral of e^{lam tau} e^{i (w (ta + tau) + ph)} over [0, T], lam = +Om and -Om
        # Ip = e^{i pa} (e^{(Om + i w) T} - 1) / (Om + i w), Im = the same with -Om
        xr, xi = ca * pr - sa * pi, ca * pi + sa * pr
        ip_re, ip_im = (xr * Om + xi * w) / den, (xi * Om - xr * w) / den
        xr, xi = ca * mr - sa * mi, ca * mi + sa * mr
        im_re, im_im = (xi * w - xr * Om) / den, -(xi * Om + xr * w) / den
        s1 = (sb * sb - sa * sa) / (2.0 * w)  # int sin cos
        s2 = 0.5 * T - (math.sin(2.0 * pb) - math.sin(2.0 * pa)) / (4.0 * w)  # int sin^2
        c2 = T - s2  # int cos^2
        r0 += -mOm2 * A * w * (al * ip_re + be * im_re + (B - A) * s1)
        r1 += A * A * w * w * c2
        r2 += mOm2 * A * w * w * (al * ip_im + be * im_im + (B - A) * s2)
        r3 += A * A * w * w * w * w * s2
    return r0, r1, r2, r3
